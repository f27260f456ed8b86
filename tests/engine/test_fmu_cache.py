"""Tier 3: an FmuCache shared by two runs, as a campaign worker shares it (orchestrator/campaigns/sweep.py).

The cache belongs to its caller: two masters given one cache read each model description once and extract
each FMU once (the same objects and folders in both runs), instantiate fresh FMUs each run (results
bit-identical to a run without a cache), and leave the folders for the owner, whose ``release`` removes
them. A master without a cache removes its own extractions when it closes.
"""
import numpy as np

from conftest import results_table
from orchestrator.engine.fmu import FmuCache
from orchestrator.engine.master import Master
from orchestrator.system.scenario import load_scenario

FIG5 = "scenarios/maccepa_fig5.toml"


def _run(root, out, cache=None):
    master = Master(load_scenario(root / FIG5, stop_time=0.2), cache)
    result = master.run(out, progress=False)
    return master, results_table(result.results)


def test_two_runs_share_descriptions_and_folders_not_instances(built_fmus, root, tmp_path):
    cache = FmuCache()
    first, a = _run(root, tmp_path / "a", cache)
    second, b = _run(root, tmp_path / "b", cache)
    _, plain = _run(root, tmp_path / "plain")
    for c in first.components:
        assert first.fmus[c].md is second.fmus[c].md
    folders = [cache.extracted(first.fmus[c].path, c) for c in first.components]
    assert all(f.is_dir() for f in folders)  # left for the owner after both runs closed
    assert a[0] == b[0] == plain[0] and np.array_equal(a[1], b[1]) and np.array_equal(a[1], plain[1])
    cache.release()
    assert not any(f.exists() for f in folders)


def test_a_master_without_a_cache_removes_its_extractions(built_fmus, root, tmp_path):
    master = Master(load_scenario(root / FIG5, stop_time=0.01))
    for inst in master.fmus.values():
        inst.instantiate()
    folders = [inst.unzip_dir for inst in master.fmus.values()]
    assert all(f.is_dir() for f in folders)
    for inst in master.fmus.values():
        inst.close()
    assert not any(f.exists() for f in folders)
