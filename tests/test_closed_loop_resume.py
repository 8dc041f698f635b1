"""An interrupted closed-loop study resumes: the tasks it finished are not computed again,
the result equals an uninterrupted run's, and the committed result holds no task store."""

import pandas as pd
import pytest

import casadi_wake.closedloop.study as study
from casadi_wake.runs.outputs import OutputError

CFG = dict(hours=0.25, seeds=2, periods_min=[7.5], controllers=["aligned", "deterministic"],
           plant="model")


def test_an_interrupted_study_resumes_with_only_the_missing_tasks(tmp_path, monkeypatch):
    fresh = study.run_study(tmp_path / "fresh", CFG, progress=False)
    real = study.seed_runs
    calls = []

    def interrupted(seed, *a, **k):
        calls.append(seed)
        if seed == 1:
            raise KeyboardInterrupt            # Ctrl-C during the second seed
        return real(seed, *a, **k)

    monkeypatch.setattr(study, "seed_runs", interrupted)
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        study.run_study(out, CFG, progress=False)
    stored = sorted(p.name for p in (out / ".casadi-wake-partial" / "tasks").iterdir())
    assert stored == ["model_ti0.15_seed0.json", "model_ti0.15_seed0.npz"]
    assert not (out / "runs.csv").exists()
    with pytest.raises(OutputError, match="--resume"):       # neither flag: refused
        study.run_study(out, CFG, progress=False)
    with pytest.raises(OutputError, match="another configuration"):
        study.run_study(out, {**CFG, "hours": 0.3}, progress=False, resume=True)
    calls.clear()
    monkeypatch.setattr(study, "seed_runs", lambda seed, *a, **k: (calls.append(seed),
                                                                     real(seed, *a, **k))[1])
    resumed = study.run_study(out, CFG, progress=False, resume=True)
    assert calls == [1]                                      # seed 0 came from the store
    cols = ["plant", "seed", "period_min", "controller", "energy", "energy_ratio",
            "yaw_travel_deg"]
    pd.testing.assert_frame_equal(resumed["runs"][cols].reset_index(drop=True),
                                  fresh["runs"][cols].reset_index(drop=True))
    a = pd.read_csv(out / "updates.csv")
    b = pd.read_csv(tmp_path / "fresh" / "updates.csv")
    pd.testing.assert_frame_equal(a, b)
    assert not (out / "tasks").exists() and not (out / ".casadi-wake-partial").exists()
