"""Python policies in the simulator: a callable plays the human. Its
observations are exactly the Gymnasium environment's for the same seed and
actions, its sessions are logged as the command line logs them (they replay,
in Python and with `adviser replay`), and a bad answer is a clear error."""

import json
import subprocess

import numpy as np
import pytest

import adviser
from adviser.gym import KitchenEnv, _fields

from conftest import ROOT


def follower(obs):
    """Follow the next-move advice; wait without it."""
    return obs["advised_move"] if obs["advised_move"] < 5 else "wait"


def test_a_policy_sees_what_the_environment_would_and_its_log_replays(study, adviser_bin, tmp_path):
    seen, chose = [], []

    def policy(obs):
        seen.append(obs)
        a = [1, 4, 2, 4, 0, 3][len(seen) % 6]
        chose.append(a)
        return a

    rows = adviser.simulate(study, "least-limiting", None, 1, 5, steps=60, policy=policy, logs=True)
    (row,) = rows
    assert row["bot"] == "policy" and row["steps_taken"] == 60 and len(seen) == 60
    # The oracle: the environments' core, reset with the participant's seed and given the same actions.
    assert set(KitchenEnv("burger-study").observation_space.spaces) == set(seen[0])
    core = adviser.KitchenCore(study, "least-limiting", 1, 1000, 1.0)
    buf = np.zeros(core.observation_width, dtype=np.int64)
    core.reset(0, row["seed"], buf)
    for i, a in enumerate(chose):
        for key, where in _fields(core):
            assert np.array_equal(np.asarray(buf[where]), np.asarray(seen[i][key])), (i, key)
        core.step(0, a, buf)
    # The log replays, in Python and with the command line.
    result = adviser.replay(row["log"], study)
    assert result["human_burgers"] == row["human_burgers"] and result["steps_taken"] == 60
    path = tmp_path / "policy.jsonl"
    path.write_text(row["log"])
    out = subprocess.run(
        [adviser_bin, "replay", str(path), "--scenario", str(ROOT / "assets" / "scenarios" / "burger-study.toml")],
        capture_output=True, text=True,
    )
    assert out.returncode == 0, out.stderr
    assert "replay identically" in out.stdout


def test_a_policy_is_deterministic_and_a_follower_never_violates(study):
    a = adviser.simulate(study, "next-move", None, 3, 8, steps=200, policy=follower, logs=True)
    b = adviser.simulate(study, "next-move", None, 3, 8, steps=200, policy=follower, logs=True)
    assert a == b
    assert all(r["safety_violated"] == 0 for r in a)
    assert sum(r["human_burgers"] for r in a) > 0
    # Without logs, the same rows less the log.
    c = adviser.simulate(study, "next-move", None, 3, 8, steps=200, policy=follower)
    assert [{k: v for k, v in r.items() if k != "log"} for r in a] == c


def test_bad_policies_and_arguments_are_clear_errors(study):
    with pytest.raises(ValueError, match="expected an action 0 to 4"):
        adviser.simulate(study, "least-limiting", None, 1, 0, steps=5, policy=lambda obs: 7)
    with pytest.raises(ValueError, match="'jump'"):
        adviser.simulate(study, "least-limiting", None, 1, 0, steps=5, policy=lambda obs: "jump")
    with pytest.raises(ValueError, match="not both"):
        adviser.simulate(study, "least-limiting", "compliant", 1, 0, policy=follower)
    with pytest.raises(ValueError, match="give a bot"):
        adviser.simulate(study, "least-limiting", None, 1, 0)
    with pytest.raises(ValueError, match="callable"):
        adviser.simulate(study, "least-limiting", None, 1, 0, policy=3)

    class Boom(RuntimeError):
        pass

    def boom(obs):
        raise Boom("from the policy")

    with pytest.raises(Boom, match="from the policy"):
        adviser.simulate(study, "least-limiting", None, 1, 0, steps=5, policy=boom)


def test_bot_rows_with_logs_equal_the_rows_without(study):
    with_logs = adviser.simulate(study, "text", "compliant", 2, 3, steps=50, logs=True)
    assert all(json.loads(r["log"].splitlines()[0])["format"] == "adviser-log" for r in with_logs)
    assert [{k: v for k, v in r.items() if k != "log"} for r in with_logs] == adviser.simulate(
        study, "text", "compliant", 2, 3, steps=50
    )
