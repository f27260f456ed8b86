"""Interoperability with other tools: export as a standard SSP archive (:mod:`.ssp_export`), the closed
loop as one container FMU (:mod:`.container`, its model description in :mod:`.container_md`), and runners of an exported archive in libcosim and
fmpy.ssp (:mod:`.cross_tools`, with fmpy.ssp's adapter in :mod:`.fmpy_ssp`). Nothing is imported here,
so importing a module stays cheap.
"""
