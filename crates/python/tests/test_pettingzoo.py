"""The PettingZoo environment: PettingZoo's own API and seed tests, each
agent's own advice, rewards per agent, rendering, bad input, and the oracle
that an `adviser simulate` session fed through the environment gives its log
byte for byte (which `adviser replay` then checks)."""

import json
import pathlib
import subprocess

import numpy as np
import pytest

pettingzoo = pytest.importorskip("pettingzoo")
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test  # noqa: E402

import adviser  # noqa: E402
from adviser.pettingzoo import env as aec_env  # noqa: E402
from adviser.pettingzoo import parallel_env  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[3]


@pytest.mark.parametrize("condition", ["least-limiting", "next-move", "no-advice", "text"])
def test_pettingzoos_api_and_seed_tests_pass(condition):
    parallel_api_test(parallel_env("burger-duo", condition=condition), num_cycles=400)
    parallel_seed_test(lambda: parallel_env("burger-duo", condition=condition))


def test_the_aec_wrapper_passes_the_aec_api_test():
    api_test(aec_env("burger-duo"), num_cycles=200)


def test_each_agent_sees_its_own_part_of_the_advice():
    # The oracle is the session's log: each step record holds the advice
    # every human was shown before it, and where each human is after it.
    env = parallel_env("burger-duo", condition="least-limiting")
    obs, _ = env.reset(seed=11)
    rng = np.random.default_rng(3)
    before, after = [], []
    for _ in range(150):
        before.append(obs)
        obs, _, terms, _, _ = env.step({a: int(rng.integers(5)) for a in env.agents})
        after.append(obs)
        assert not any(terms.values())
    records = [json.loads(line) for line in env.log().splitlines()[1:] if '"inputs"' in line]
    assert len(records) == 150
    differed = 0
    for record, shown, now in zip(records, before, after):
        for h, agent in enumerate(env.possible_agents):
            advice = record["advice"][h]
            assert int(shown[agent]["forbidden"].sum()) == len(advice.get("forbidden", [])), (h, advice)
            assert int(shown[agent]["encouraged"].sum()) == len(advice.get("encouraged", [])), (h, advice)
            if record["reset"]:
                continue  # a violation put everyone back: the record has where it happened
            pos = record["humans"][h]["pos"]
            assert now[agent]["human"].tolist() == [pos["x"], pos["y"]]
            other = record["humans"][1 - h]["pos"]
            assert now[agent]["others"][0][:2].tolist() == [other["x"], other["y"]]
        if record["advice"][0] != record["advice"][1]:
            differed += 1
    assert differed > 0, "the split gives the humans different advice"


def test_rewards_count_each_agents_burgers_and_violations_and_episodes_truncate():
    env = parallel_env("burger-duo", condition="no-advice", max_steps=300, violation_penalty=2.0)
    env.reset(seed=5)
    rng = np.random.default_rng(1)
    total = {a: 0.0 for a in env.possible_agents}
    steps = 0
    while env.agents:
        _, rewards, _, truncs, _ = env.step({a: int(rng.integers(5)) for a in env.agents})
        for a, r in rewards.items():
            total[a] += r
        steps += 1
    assert steps == 300 and all(truncs.values())
    results = env.results()
    for h, a in enumerate(env.possible_agents):
        assert total[a] == results[h]["burgers"] - 2.0 * results[h]["violations"], (a, results[h])
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})


def test_a_simulated_session_fed_through_the_environment_gives_its_log_byte_for_byte(adviser_bin, tmp_path):
    subprocess.run(
        [adviser_bin, "simulate", "--scenario", str(ROOT / "assets/scenarios/burger-duo.toml"),
         "--condition", "least-limiting", "--bot", "random", "--participants", "1", "--seed", "7",
         "--duration-steps", "120", "--logs", str(tmp_path)],
        check=True, capture_output=True,
    )
    [path] = list(tmp_path.glob("*.jsonl"))
    text = path.read_text()
    lines = text.splitlines()
    header = json.loads(lines[0])
    env = parallel_env("burger-duo", condition="least-limiting", priority="fixed")
    env.reset(seed=header["seed"], options={"session_id": header["session_id"], "participant_ids": header["participant_ids"]})
    code = {"up": 0, "down": 1, "left": 2, "right": 3}
    for line in lines[1:]:
        record = json.loads(line)
        if "inputs" not in record:
            continue
        actions = [code[i["key"]] if isinstance(i, dict) and "key" in i else 4 for i in record["inputs"]]
        env.step(dict(zip(env.possible_agents, actions)))
    assert env.log() == text
    # And the environment's own episodes replay.
    out = tmp_path / "env.jsonl"
    env.reset(seed=9)
    rng = np.random.default_rng(2)
    for _ in range(80):
        env.step({a: int(rng.integers(5)) for a in env.agents})
    out.write_text(env.log())
    subprocess.run([adviser_bin, "replay", str(out)], check=True, capture_output=True)
    assert adviser.replay_crowd(env.log(), env.tables)


def test_rendering_as_text_and_as_an_image():
    env = parallel_env("burger-duo", render_mode="ansi")
    env.reset(seed=1)
    text = env.render()
    assert "1" in text and "2" in text and "R" in text and text.endswith("robot 0\n")
    env = parallel_env("burger-duo", render_mode="rgb_array")
    env.reset(seed=1)
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3 and img.shape[0] % 16 == 0
    assert len({tuple(p) for p in img.reshape(-1, 3)}) >= 6, "walls, floors, trays, plates, the robot and the humans"


def test_bad_input_is_a_clear_python_error():
    with pytest.raises(ValueError, match="no-such-kitchen"):
        parallel_env("no-such-kitchen")
    with pytest.raises(ValueError, match="render_mode"):
        parallel_env("burger-duo", render_mode="human")
    with pytest.raises(ValueError, match="condition"):
        parallel_env("burger-duo", condition="loud")
    env = parallel_env("burger-duo")
    env.reset(seed=1)
    with pytest.raises(ValueError, match="human 1: action 7"):
        env.step({"human_0": 0, "human_1": 7})
    with pytest.raises(ValueError, match="human_5"):
        env.step({"human_0": 0, "human_1": 0, "human_5": 1})
    with pytest.raises(ValueError, match="no action"):
        env.step({"human_0": 0})
    with pytest.raises(ValueError, match="human_9"):
        env.observation_space("human_9")


def test_python_policies_play_several_humans_in_the_simulator_and_see_the_environments_observations(adviser_bin, tmp_path):
    duo = adviser.synthesize("burger-duo")
    seen = [[], []]
    rng = np.random.default_rng(4)

    def player(h):
        def choose(obs):
            seen[h].append(obs)
            return int(rng.integers(5)) if h == 0 else ("wait" if obs["advised_move"] == 5 else obs["advised_move"])
        return choose

    rows = adviser.simulate_crowd(duo, "next-move", None, 1, 3, steps=90, policies=[player(0), player(1)], logs=True)
    assert [r["bot"] for r in rows] == ["policy", "policy"] and rows[0]["steps_taken"] == 90
    log = rows[0]["log"]
    assert rows[1]["log"] == log
    # The oracle: the environment reset to the same session, fed the same inputs, gives the same observations.
    header = json.loads(log.splitlines()[0])
    env = parallel_env(duo, condition="next-move", priority="nearest")
    obs, _ = env.reset(seed=header["seed"], options={"session_id": header["session_id"], "participant_ids": header["participant_ids"]})
    code = {"up": 0, "down": 1, "left": 2, "right": 3}
    records = [json.loads(line) for line in log.splitlines()[1:] if '"inputs"' in line]
    for i, record in enumerate(records):
        for h, agent in enumerate(env.possible_agents):
            mine = {k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in obs[agent].items()}
            assert mine == seen[h][i], (i, h)
        actions = [code[x["key"]] if isinstance(x, dict) and "key" in x else 4 for x in record["inputs"]]
        obs, *_ = env.step(dict(zip(env.possible_agents, actions)))
    assert env.log() == log
    path = tmp_path / "policies.jsonl"
    path.write_text(log)
    subprocess.run([adviser_bin, "replay", str(path)], check=True, capture_output=True)
    # Bots with logs=True: the very logs `adviser simulate` writes.
    rows = adviser.simulate_crowd(duo, "least-limiting", ["random"], 2, 7, steps=60, priority="fixed", logs=True)
    subprocess.run(
        [adviser_bin, "simulate", "--scenario", str(ROOT / "assets/scenarios/burger-duo.toml"), "--condition",
         "least-limiting", "--bot", "random", "--participants", "2", "--seed", "7", "--duration-steps", "60",
         "--logs", str(tmp_path / "cli")],
        check=True, capture_output=True,
    )
    for r in rows[::2]:
        assert (tmp_path / "cli" / f"{r['session_id']}.jsonl").read_text() == r["log"]


def test_bad_policies_are_clear_errors():
    duo = adviser.synthesize("burger-duo")
    with pytest.raises(ValueError, match="not both"):
        adviser.simulate_crowd(duo, "least-limiting", ["random"], 1, 1, policies=[lambda o: 4])
    with pytest.raises(ValueError, match="bots .* or policies"):
        adviser.simulate_crowd(duo, "least-limiting", None, 1, 1)
    with pytest.raises(ValueError, match="3 policies for 2 humans"):
        adviser.simulate_crowd(duo, "least-limiting", None, 1, 1, policies=[lambda o: 4] * 3)
    with pytest.raises(ValueError, match="policy 1 is not callable"):
        adviser.simulate_crowd(duo, "least-limiting", None, 1, 1, policies=[lambda o: 4, 4])
    with pytest.raises(ValueError, match="human 1's policy: the policy returned 'jump'"):
        adviser.simulate_crowd(duo, "least-limiting", None, 1, 1, policies=[lambda o: 4, lambda o: "jump"])
    with pytest.raises(ZeroDivisionError):
        adviser.simulate_crowd(duo, "least-limiting", None, 1, 1, policies=[lambda o: 1 / 0])


@pytest.mark.parametrize("condition", ["least-limiting", "no-advice", "text"])
def test_one_human_gives_the_gymnasium_environments_trajectories(condition):
    from adviser.gym import KitchenEnv

    penv = parallel_env("burger-study", condition=condition)
    genv = KitchenEnv(condition=condition)
    assert penv.tables.human_propositions == ["patty_h", "buns_h", "tomato_h", "ketchup_h", "lettuce_h"], "one per tray"
    po, _ = penv.reset(seed=123)
    go, _ = genv.reset(options={"session_seed": 123})
    rng = np.random.default_rng(0)
    for t in range(300):
        mine = po["human_0"]
        assert mine["others"].shape == (0, 3)
        for key, value in go.items():
            assert np.array_equal(np.asarray(value), np.asarray(mine[key])), (t, key)
        action = int(rng.integers(5))
        po, pr, _, ptrunc, _ = penv.step({"human_0": action})
        go, gr, _, gtrunc, _ = genv.step(action)
        assert pr["human_0"] == gr and ptrunc["human_0"] == gtrunc
    assert not penv.agents


def test_next_move_for_one_human_is_the_gymnasium_environments():
    # A one-human kitchen's next moves are its exact policy, which sessions of several humans do not use.
    with pytest.raises(ValueError, match="exact NextMove policy is for a one-human session"):
        parallel_env("burger-study", condition="next-move")
