"""Recorded study sessions as Minari datasets (offline RL, behaviour cloning).

``from_export(path)`` reads a study export, the ``study.sqlite`` copy
(``GET /api/export/study.sqlite``, or ``adviser backup``'s files) or
``sessions.json?log=true``, and writes one Minari dataset per kitchen and
condition: each participant's session an episode (a room's session one
episode per seat), observations as the environment gives them before each
step (``adviser.gym.KitchenEnv`` for one human, ``adviser.pettingzoo`` per
seat for several), actions the participant's inputs (0 up, 1 down, 2 left, 3
right, 4 wait; a withdrawal is recorded as 4), the environment's rewards,
every episode truncated at its last step, and in ``infos`` per step
``advice_shown``, ``followed``, ``violation`` and ``collision``. Pilot
sessions are left out unless ``include_pilot=True``; sessions without game
steps are left out. Each log is replayed against the tables on the way (a
log that does not replay is an ``adviser.LogError`` naming the step)::

    datasets = adviser.datasets.from_export("study.sqlite")
    ds = minari.load_dataset("adviser/burger-study/least-limiting-v0")

An episode's ``id`` is its order in the export; its metadata carries the
session's seed: ``KitchenEnv().reset(options={"session_seed": seed})`` then
the episode's actions reproduce its observations.
"""

from __future__ import annotations

import json
import pathlib
import shutil
import sqlite3
import warnings
from typing import Any, Iterable

import numpy as np

try:
    import minari
    from minari.data_collector import EpisodeBuffer
except ImportError as e:  # pragma: no cover - depends on the environment
    raise ImportError("adviser.datasets needs minari: pip install 'adviser[datasets]'") from e

from . import LogError, log_episodes
from .gym import KitchenEnv, _tables

__all__ = ["ExportError", "from_export", "sessions_of_export"]


class ExportError(ValueError):
    """The export cannot be read, or has no session logs to make episodes of."""


def _logs(db: sqlite3.Connection, query: str) -> Iterable[dict[str, Any]]:
    """The logs of `query`'s rows (key, participant id, pilot, line text), grouped by key in row order."""
    current = None
    for key, pid, pilot, text in db.execute(query):
        if current is None or current["session"] != key:
            if current is not None:
                yield current
            current = {"session": key, "participant_id": pid, "pilot": bool(pilot), "log": []}
        current["log"].append(text)
    if current is not None:
        yield current


def _sqlite_sessions(path: pathlib.Path) -> Iterable[dict[str, Any]]:
    uri = f"file:{path}?mode=ro"
    try:
        db = sqlite3.connect(uri, uri=True)
        db.execute("SELECT 1 FROM sessions LIMIT 1")
    except sqlite3.Error as e:
        raise ExportError(f"{path}: not a study database ({e})") from e
    try:
        # One pass over each lines table, in session order (not a query per session).
        yield from _logs(db, "SELECT s.session, s.participant_id, s.pilot, l.text FROM lines l "
                         "JOIN sessions s ON s.id = l.sid ORDER BY l.sid, l.n")
        tables = {n for (n,) in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if "rooms" in tables:
            yield from _logs(db, "SELECT r.room, NULL, r.pilot, l.text FROM room_lines l "
                             "JOIN rooms r ON r.id = l.rid ORDER BY l.rid, l.n")
    finally:
        db.close()


def _json_sessions(path: pathlib.Path) -> Iterable[dict[str, Any]]:
    try:
        rows = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise ExportError(f"{path}: not a sessions.json export ({e})") from e
    if not isinstance(rows, list):
        raise ExportError(f"{path}: not a sessions.json export (a list of sessions)")
    with_logs = [r for r in rows if isinstance(r, dict) and "log" in r]
    if rows and not with_logs:
        raise ExportError(f"{path}: the export has no session logs: export sessions.json with ?log=true")
    for r in with_logs:
        if r["log"]:
            yield {
                "session": r.get("session"),
                "participant_id": r.get("participant_id"),
                "pilot": str(r.get("pilot")) == "True",
                "log": r["log"],
            }


def sessions_of_export(path: str | pathlib.Path) -> list[dict[str, Any]]:
    """The sessions of an export that have a log: dicts of ``session``,
    ``participant_id``, ``pilot`` and ``log`` (its lines)."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise ExportError(f"{path}: no such file")
    head = path.open("rb").read(16)
    sessions = list(_sqlite_sessions(path) if head.startswith(b"SQLite format 3") else _json_sessions(path))
    if not sessions:
        raise ExportError(f"{path}: the export has no session logs")
    return sessions


def _spaces(tables: Any, condition: str, humans: int):
    if humans == 1:
        env = KitchenEnv(tables, condition=condition)
        return env.observation_space, env.action_space, env
    from .pettingzoo import parallel_env

    penv = parallel_env(tables, condition=condition)
    agent = penv.possible_agents[0]
    return penv.observation_space(agent), penv.action_space(agent), None


def _split(obs: np.ndarray, trays: int, humans: int, propositions: int) -> dict[str, np.ndarray]:
    """Flat observation rows as the environment's Dict keys (batched over rows)."""
    if humans == 1:
        b = 6 + 2 * trays
        return {
            "human": obs[:, 0:2],
            "human_reach": obs[:, 2],
            "robot": obs[:, 3:5],
            "robot_reach": obs[:, 5],
            "human_inventory": obs[:, 6 : 6 + trays],
            "robot_inventory": obs[:, 6 + trays : b],
            "forbidden": obs[:, b : b + propositions],
            "encouraged": obs[:, b + propositions : b + 2 * propositions],
            "advised_move": obs[:, b + 2 * propositions],
        }
    o = 6 + 3 * (humans - 1)
    return {
        "human": obs[:, 0:2],
        "human_reach": obs[:, 2],
        "robot": obs[:, 3:5],
        "robot_reach": obs[:, 5],
        "others": obs[:, 6:o].reshape(len(obs), humans - 1, 3),
        "human_inventory": obs[:, o : o + trays],
        "robot_inventory": obs[:, o + trays : o + 2 * trays],
        "forbidden": obs[:, o + 2 * trays : o + 3 * trays],
        "encouraged": obs[:, o + 3 * trays : o + 4 * trays],
        "advised_move": obs[:, o + 4 * trays],
    }


def from_export(
    path: str | pathlib.Path,
    *,
    namespace: str = "adviser",
    include_pilot: bool = False,
    violation_penalty: float = 1.0,
    scenarios: dict[str, Any] | None = None,
    overwrite: bool = False,
    author: str | None = None,
    author_email: str | None = None,
    code_permalink: str | None = None,
) -> dict[str, "minari.MinariDataset"]:
    """Write one Minari dataset per kitchen and condition from the export at
    ``path``; returns them by id (``NAMESPACE/SCENARIO/CONDITION-v0``).

    ``scenarios`` maps a scenario id to its tables or scenario file (default:
    the shipped scenario of that id); a log recorded with other tables is an
    ``adviser.LogError``. ``overwrite=True`` replaces datasets of the same id.
    ``author``, ``author_email`` and ``code_permalink`` go into the datasets'
    metadata. Datasets go where Minari keeps them (``MINARI_DATASETS_PATH``).
    """
    scenarios = scenarios or {}
    groups: dict[tuple[str, str, int], list[dict[str, Any]]] = {}
    tables_of: dict[str, Any] = {}
    for s in sessions_of_export(path):
        if s["pilot"] and not include_pilot:
            continue
        header = json.loads(s["log"][0])
        scenario = header.get("scenario")
        if scenario not in tables_of:
            tables_of[scenario] = _tables(scenarios.get(scenario, scenario))
        tables = tables_of[scenario]
        text = "\n".join(s["log"]) + "\n"
        try:
            episodes = log_episodes(tables, text, violation_penalty)
        except LogError as e:
            raise LogError(f"session {s['session']}: {e}") from e
        humans = int(header.get("humans", 1))
        for ep in episodes:
            if len(ep["actions"]) == 0:
                continue
            ep["pilot"] = s["pilot"]
            groups.setdefault((scenario, ep["condition"], humans), []).append(ep)
    if not groups:
        raise ExportError(f"{path}: no session with game steps (pilot sessions are left out unless include_pilot=True)")
    out = {}
    for (scenario, condition, humans), episodes in sorted(groups.items()):
        tables = tables_of[scenario]
        dataset_id = f"{namespace}/{scenario}/{condition}-v0"
        where = pathlib.Path(minari.storage.get_dataset_path(dataset_id))
        if where.exists():
            if not overwrite:
                raise ExportError(f"dataset {dataset_id} exists ({where}): pass overwrite=True to replace it")
            shutil.rmtree(where)
        obs_space, act_space, env = _spaces(tables, condition, humans)
        trays = len(obs_space["human_inventory"].low)
        props = len(obs_space["forbidden"].low)
        buffers = []
        for i, ep in enumerate(episodes):
            n = len(ep["actions"])
            infos = {
                key: np.concatenate([[False], ep[key]]).astype(np.bool_)
                for key in ("advice_shown", "followed", "violation", "collision")
            }
            infos["seed"] = np.full(n + 1, ep["seed"], dtype=np.uint64)
            infos["seat"] = np.full(n + 1, ep["seat"], dtype=np.int64)
            buffers.append(
                EpisodeBuffer(
                    id=i,
                    observations=_split(ep["observations"], trays, humans, props),
                    actions=ep["actions"],
                    rewards=ep["rewards"].tolist(),
                    terminations=[False] * n,
                    truncations=[False] * (n - 1) + [True],
                    infos=infos,
                )
            )
        kwargs: dict[str, Any] = {
            "author": author,
            "author_email": author_email,
            "code_permalink": code_permalink,
            "dataset_id": dataset_id,
            "buffer": buffers,
            "observation_space": obs_space,
            "action_space": act_space,
            "algorithm_name": "human participants" if humans == 1 else "human participants (a seat per episode)",
            "description": (
                f"adviser study sessions, kitchen {scenario}, condition {condition}, {humans} human(s): "
                f"{len(episodes)} episodes; infos hold advice_shown, followed, violation, collision, seed, seat"
            ),
        }
        if env is not None and isinstance(scenarios.get(scenario, scenario), str):
            # A shipped kitchen: the dataset names the environment that recovers it.
            import gymnasium as gym

            kwargs["env"] = gym.make("adviser/Kitchen-v0", scenario=scenario, condition=condition).spec
        with warnings.catch_warnings():
            # Minari recommends an author, a permalink and an evaluation env; they are the caller's to give.
            warnings.filterwarnings("ignore", message=r"`(author|author_email|code_permalink|eval_env)` is set to None")
            warnings.filterwarnings("ignore", message=r"env_spec is None")  # a room's seats: no Gymnasium env
            out[dataset_id] = minari.create_dataset_from_buffers(**{k: v for k, v in kwargs.items() if v is not None})
    return out
