"""Speed of adviser from Python, measured in one run (python bench.py):
synthesis of the study kitchen, KitchenEnv.step with observations,
KitchenVecEnv steps per second, and the PettingZoo environment's agent-steps
per second on burger-duo (random actions, parallel_env; when pettingzoo is
installed)."""

import json
import time

import numpy as np

import adviser
from adviser.gym import KitchenEnv, KitchenVecEnv


def best(f, n):
    return min(f() for _ in range(n))


def synth():
    t0 = time.perf_counter()
    adviser.synthesize("burger-study")
    return time.perf_counter() - t0


def env_steps(steps=200_000):
    env = KitchenEnv()
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(0, 5, size=steps).tolist()
    t0 = time.perf_counter()
    for a in actions:
        _, _, _, trunc, _ = env.step(a)
        if trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def vec_steps(num_envs=4096, calls=300, copy=False):
    venv = KitchenVecEnv(num_envs, copy=copy)
    venv.reset(seed=0)
    actions = np.random.default_rng(0).integers(0, 5, size=(calls, num_envs))
    t0 = time.perf_counter()
    for a in actions:
        venv.step(a)
    return num_envs * calls / (time.perf_counter() - t0)


def dataset_export(sessions=1000):
    """Seconds to turn `sessions` recorded sessions (a sessions.json export with logs) into Minari datasets."""
    import os
    import tempfile

    import adviser.datasets

    t = adviser.synthesize("burger-study")
    rows = adviser.simulate(t, "least-limiting", "compliance=0.9", sessions, 1, logs=True)
    export = [{"session": r["participant_id"], "participant_id": r["participant_id"], "pilot": "False",
               "log": r["log"].splitlines()} for r in rows]
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "sessions.json")
        with open(path, "w") as f:
            json.dump(export, f)
        os.environ["MINARI_DATASETS_PATH"] = os.path.join(d, "minari")
        t0 = time.perf_counter()
        adviser.datasets.from_export(path)
        return time.perf_counter() - t0


def overcooked_env_steps(seconds=2.0):
    """Overcooked-AI's environment (cramped_room, two random agents), when installed:
    environment steps per second, each step one action per agent."""
    from overcooked_ai_py.mdp.actions import Action
    from overcooked_ai_py.mdp.overcooked_env import OvercookedEnv
    from overcooked_ai_py.mdp.overcooked_mdp import OvercookedGridworld

    env = OvercookedEnv.from_mdp(OvercookedGridworld.from_layout_name("cramped_room"), horizon=400, info_level=0)
    env.reset()
    rng = np.random.default_rng(0)
    acts = Action.ALL_ACTIONS
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        _, _, done, _ = env.step((acts[rng.integers(len(acts))], acts[rng.integers(len(acts))]))
        n += 1
        if done:
            env.reset()
    return n / (time.perf_counter() - t0)


def pettingzoo_agent_steps(steps=100_000):
    from adviser.pettingzoo import parallel_env

    env = parallel_env("burger-duo")
    env.reset(seed=0)
    agents = env.possible_agents
    actions = np.random.default_rng(0).integers(0, 5, size=(steps, len(agents))).tolist()
    t0 = time.perf_counter()
    for row in actions:
        env.step(dict(zip(agents, row)))
        if not env.agents:
            env.reset()
    return steps * len(agents) / (time.perf_counter() - t0)


if __name__ == "__main__":
    report = {
        "synthesize_study_ms": round(best(synth, 20) * 1e3, 2),
        "kitchen_env_steps_per_s": round(best(lambda: -env_steps(), 3) * -1),
        "kitchen_vec_env_steps_per_s": round(best(lambda: -vec_steps(), 3) * -1),
        "kitchen_vec_env_copy_steps_per_s": round(best(lambda: -vec_steps(copy=True), 3) * -1),
    }
    try:
        import pettingzoo  # noqa: F401

        report["pettingzoo_duo_agent_steps_per_s"] = round(best(lambda: -pettingzoo_agent_steps(), 3) * -1)
    except ImportError:
        report["pettingzoo_duo_agent_steps_per_s"] = None
    try:
        report["overcooked_cramped_room_env_steps_per_s"] = round(best(lambda: -overcooked_env_steps(), 3) * -1)
    except ImportError:
        report["overcooked_cramped_room_env_steps_per_s"] = None
    try:
        import minari  # noqa: F401

        report["dataset_export_1000_sessions_s"] = round(dataset_export(), 2)
    except ImportError:
        report["dataset_export_1000_sessions_s"] = None
    print(json.dumps(report, indent=2))
