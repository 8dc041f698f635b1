"""The peer cache (issue 24): a second study of the same set-up reuses the runs of aligned,
floris_table and oracle instead of computing them, its numbers equal the first study's, a key
changes with everything that determines a run, an entry is never replaced and an interrupted
run is never stored."""

import shutil
from pathlib import Path

import pandas as pd
import pytest

import casadi_wake.closedloop.runner as setup
import casadi_wake.closedloop.study as study
from casadi_wake.closedloop import peer_cache as pc

CFG = dict(hours=0.25, seeds=1, periods_min=[7.5],
           controllers=["aligned", "deterministic", "oracle"], plant="model")


def _count_simulations(monkeypatch):
    real = setup.simulate
    kinds = []

    def counting(inflow, plant, ctl, *a, **k):
        kinds.append(ctl.kind)
        return real(inflow, plant, ctl, *a, **k)

    monkeypatch.setattr(setup, "simulate", counting)
    return kinds


def test_a_second_study_reuses_the_peers_and_gives_the_same_numbers(tmp_path, monkeypatch):
    cache = tmp_path / "peers"
    kinds = _count_simulations(monkeypatch)
    first = study.run_study(tmp_path / "a", CFG, progress=False, peer_cache=cache)
    assert sorted(kinds) == ["aligned", "deterministic", "oracle"]
    assert len(list(cache.glob("run_*.json"))) == 2          # aligned and oracle stored
    kinds.clear()
    second = study.run_study(tmp_path / "b", CFG, progress=False, peer_cache=cache)
    assert kinds == ["deterministic"]                        # the peers came from the cache
    cols = ["seed", "period_min", "controller", "energy", "energy_ratio", "yaw_travel_deg",
            "energy_gain_vs_aligned_pct"]
    pd.testing.assert_frame_equal(second["runs"][cols], first["runs"][cols])
    assert second["runs"].set_index("controller").from_peer_cache.to_dict() == {
        "aligned": True, "deterministic": False, "oracle": True}
    for name in ("updates.csv", "paired.csv"):
        pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "b" / name),
                                      pd.read_csv(tmp_path / "a" / name))
    assert "2 of 3 runs (aligned, oracle) reused from the peer cache" in second["summary"]
    assert "peer cache" not in first["summary"]


def test_without_a_cache_folder_nothing_is_stored_or_reused(tmp_path, monkeypatch):
    kinds = _count_simulations(monkeypatch)
    study.run_study(tmp_path / "a", CFG, progress=False)
    study.run_study(tmp_path / "b", CFG, progress=False)
    assert sorted(kinds) == sorted(["aligned", "deterministic", "oracle"] * 2)


def test_the_key_changes_with_everything_that_determines_a_run(tmp_path, monkeypatch):
    base = dict(plant="floris", ti=0.1, seed=3, period_min=12.5, kind="oracle", hours=3.0,
                advection_delay=False, power_exponent=None, floris_config="defaults")
    k0 = pc.peer_key(**base)
    assert pc.peer_key(**base) == k0
    for name, value in (("plant", "floris-cc"), ("ti", 0.06), ("seed", 4), ("period_min", 25.0),
                        ("kind", "aligned"), ("hours", 1.5), ("advection_delay", True),
                        ("power_exponent", 2.0)):
        assert pc.peer_key(**{**base, name: value}) != k0, name
    yaml = tmp_path / "f.yaml"                                 # a FLORIS file by its content
    yaml.write_text("a: 1\n")
    ka = pc.peer_key(**{**base, "floris_config": str(yaml)})
    yaml.write_text("a: 2\n")
    assert pc.peer_key(**{**base, "floris_config": str(yaml)}) != ka
    assert pc.peer_key(**{**base, "floris_config": object()}) is None   # not keyable
    copy = tmp_path / "pkg"                               # the source of a module a run runs
    shutil.copytree(pc._package_dir(), copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(pc, "_package_dir", lambda: copy)
    assert pc.peer_key(**base) == k0
    with open(copy / "closedloop" / "peers.py", "a") as fh:
        fh.write("\n# changed\n")
    assert pc.peer_key(**base) != k0
    k1 = pc.peer_key(**base)
    with open(copy / "wake" / "graph" / "wake.py", "a") as fh:   # the model: in every key
        fh.write("# the set-up builds the controllers' model\n")
    assert pc.peer_key(**base) != k1
    k2 = pc.peer_key(**base)
    with open(copy / "closedloop" / "planning.py", "a") as fh:   # the package's planning:
        fh.write("# a change to how the package plans\n")         # no cached run runs it
    assert pc.peer_key(**base) == k2


def test_an_entry_is_never_replaced_and_an_interrupted_run_never_stored(tmp_path,
                                                                         monkeypatch):
    cache = tmp_path / "peers"
    study.run_study(tmp_path / "a", CFG, progress=False, peer_cache=cache)
    files = {p: p.stat().st_mtime_ns for p in cache.iterdir()}
    (cache / "notes.txt").write_text("mine")                 # a user's file beside it
    study.run_study(tmp_path / "b", CFG, progress=False, peer_cache=cache)
    assert {p: p.stat().st_mtime_ns for p in cache.iterdir() if p.name != "notes.txt"} == files
    assert (cache / "notes.txt").read_text() == "mine"

    real = setup.simulate

    def interrupted(inflow, plant, ctl, *a, **k):
        if ctl.kind == "aligned":
            raise KeyboardInterrupt
        return real(inflow, plant, ctl, *a, **k)

    fresh = tmp_path / "fresh"
    monkeypatch.setattr(setup, "simulate", interrupted)
    with pytest.raises(KeyboardInterrupt):
        study.run_study(tmp_path / "c", {**CFG, "first_seed": 5}, progress=False, peer_cache=fresh)
    assert not fresh.exists() or not list(fresh.glob("run_*"))


def test_a_file_named_as_the_cache_folder_is_refused_before_any_work(tmp_path):
    f = tmp_path / "peers"
    f.write_text("x")
    with pytest.raises(ValueError, match=f"--peer-cache {f}: is a file"):
        study.run_study(tmp_path / "a", CFG, progress=False, peer_cache=f)
    assert not (tmp_path / "a").exists()


def test_the_sources_are_the_import_closure_of_the_peer_modules(tmp_path, monkeypatch):
    """The key's files come from the import graph: a module a peer module starts to import
    joins the key without anyone listing it; the package controllers' planning never does."""
    listed = set(pc.peer_sources())
    assert {"closedloop/simulate.py", "closedloop/peers.py", "closedloop/plant.py",
            "closedloop/inflow.py", "closedloop/setup.py", "_util/angles.py",
            "wake/farm.py"} <= listed
    assert not {"closedloop/planning.py", "closedloop/controllers.py", "closedloop/runner.py",
                "estimation/tracking.py", "control/setpoints.py"} & listed
    copy = tmp_path / "pkg"
    shutil.copytree(pc._package_dir(), copy, ignore=shutil.ignore_patterns("__pycache__"))
    (copy / "_util" / "extra.py").write_text("X = 1\n")
    with open(copy / "closedloop" / "inflow.py", "a") as fh:
        fh.write("\n\ndef _late():\n    from .._util.extra import X\n    return X\n")
    assert "_util/extra.py" in pc.peer_sources(copy)
    assert "_util/extra.py" not in listed


# ------------------------------------------- issue 34: a damaged or crafted entry is data
def _entries(cache):
    """``{controller: json path}`` of the cache's entries."""
    import json

    return {json.loads(p.read_text())["runs"][0]["kind"]: p for p in cache.glob("run_*.json")}


def _tamper_case(tmp_path, monkeypatch, caplog, tamper):
    import logging

    cache = tmp_path / "peers"
    first = study.run_study(tmp_path / "a", CFG, progress=False, peer_cache=cache)
    tamper(_entries(cache))
    kinds = _count_simulations(monkeypatch)
    with caplog.at_level(logging.WARNING):
        second = study.run_study(tmp_path / "b", CFG, progress=False, peer_cache=cache)
    cols = ["seed", "period_min", "controller", "energy", "energy_gain_vs_aligned_pct"]
    pd.testing.assert_frame_equal(second["runs"][cols], first["runs"][cols])
    return kinds, caplog.text


def _scale_npz(path, factor):
    import numpy as np

    with np.load(path) as z:
        arrays = {k: z[k] * (factor if k.endswith("power_tn") else 1) for k in z.files}
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


def test_an_entry_whose_numbers_were_changed_is_recomputed_with_a_warning(tmp_path,
                                                                          monkeypatch, caplog):
    def scale(entries):
        _scale_npz(entries["oracle"].with_suffix(".npz"), 1.5)

    kinds, log = _tamper_case(tmp_path, monkeypatch, caplog, scale)
    assert sorted(kinds) == ["deterministic", "oracle"]          # the oracle again
    assert "does not match the sha256" in log and ".npz" in log


def test_a_truncated_entry_is_recomputed_with_a_warning(tmp_path, monkeypatch, caplog):
    def cut(entries):
        npz = entries["aligned"].with_suffix(".npz")
        npz.write_bytes(npz.read_bytes()[:300])

    kinds, log = _tamper_case(tmp_path, monkeypatch, caplog, cut)
    assert sorted(kinds) == ["aligned", "deterministic"]
    assert "computed again" in log


def test_an_entry_with_a_damaged_json_is_recomputed(tmp_path, monkeypatch, caplog):
    def damage(entries):
        entries["aligned"].write_text("{not json")

    kinds, log = _tamper_case(tmp_path, monkeypatch, caplog, damage)
    assert sorted(kinds) == ["aligned", "deterministic"] and "not readable json" in log


def test_an_aligned_run_refingerprinted_as_the_oracle_is_not_reused(tmp_path, monkeypatch,
                                                                    caplog):
    import json

    def swap(entries):
        oracle, aligned = entries["oracle"], entries["aligned"]
        key = json.loads(oracle.read_text())["fingerprint"]
        rec = json.loads(aligned.read_text())
        rec["fingerprint"] = key                   # the oracle's key, the aligned run
        oracle.write_text(json.dumps(rec))
        oracle.with_suffix(".npz").write_bytes(aligned.with_suffix(".npz").read_bytes())

    kinds, log = _tamper_case(tmp_path, monkeypatch, caplog, swap)
    assert sorted(kinds) == ["deterministic", "oracle"]
    assert "the run of aligned, not of oracle" in log


def test_a_peer_cache_inside_out_is_refused_before_any_work(tmp_path):
    from casadi_wake.runs.outputs import OutputError

    with pytest.raises(OutputError, match="--peer-cache .* lies inside --out"):
        study.run_study(tmp_path / "a", CFG, progress=False, peer_cache=tmp_path / "a" / "peers")
    assert not (tmp_path / "a").exists()
