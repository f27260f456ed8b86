"""The system description: what is co-simulated, checked before anything runs. SSP system structures
(:mod:`.ssd` reads a ``.ssd``, :mod:`.ssd_writer` writes one, :mod:`.ssp_archive` loads an ``.ssp``
archive as a scenario), the TOML scenario and its overrides (:mod:`.scenario`), the checks of
connections, parameters and recorded signals (:mod:`.wiring`), the FMU interface contracts of
``check-fmu`` (:mod:`.contract`) and the project's systems as connection lists (:mod:`.systems`).
Nothing is imported here, so importing a module stays cheap.
"""
