"""PettingZoo environments over adviser's kitchens for several humans.

``parallel_env(scenario, condition=..., priority=..., duty=...)`` is a
``pettingzoo.ParallelEnv`` with one agent per human (``human_0``,
``human_1``, ...); the robot follows its synthesized strategy. Every agent
sees its own part of the advice (the split assumption's part it is shown)::

    >>> from adviser.pettingzoo import parallel_env
    >>> env = parallel_env("burger-duo", condition="least-limiting")
    >>> obs, infos = env.reset(seed=1)
    >>> sorted(obs)
    ['human_0', 'human_1']
    >>> obs, rewards, terms, truncs, infos = env.step({a: 4 for a in env.agents})

Actions (``Discrete(5)``, per agent): 0 up, 1 down, 2 left, 3 right, 4
wait. Pressing towards a tray or the plate reaches into it; a reach
withdraws by itself on the next step (any action then is the withdrawal); a
move that is not possible (off the floor, into another human) is a wait.
Observations (a ``Dict`` per agent): ``human`` and ``robot`` cells (x, y),
``human_reach`` and ``robot_reach`` (0 nothing, 1 the plate, 2 + t tray t),
``others`` (each other human's x, y, reach, in agent order), both
inventories (one flag per tray), the advice the agent is shown:
``forbidden`` and ``encouraged`` trays (one flag per tray) and
``advised_move`` (the next-move advice as an action, 5 when none). Reward
per agent: +1 per burger it delivers, ``-violation_penalty`` per violation
of its own. Episodes never terminate (``terminations`` are all False); all
agents are truncated together after ``max_steps`` steps (300, the study's
120 s), and ``agents`` is then empty.

``reset(seed=s, options={"session_id": ..., "participant_ids": [...]})``
starts the session ``adviser simulate`` would start with seed ``s``: fed
the same inputs, ``env.log()`` is that session's log byte for byte (and
``adviser replay`` checks it). ``render_mode="ansi"`` gives the kitchen as
text, ``"rgb_array"`` as an image (16 pixels per cell).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

try:
    from gymnasium import spaces
    from pettingzoo import ParallelEnv
    from pettingzoo.utils import parallel_to_aec
except ImportError as e:  # pragma: no cover - depends on the environment
    raise ImportError("adviser.pettingzoo needs pettingzoo: pip install 'adviser[pettingzoo]'") from e

from . import CrowdCore
from .gym import _check_render_mode, _tables

__all__ = ["KitchenParallelEnv", "env", "parallel_env"]

# Cell colours of the rgb_array image: wall, robot floor, human floor, tray, plate, robot, then each human.
_COLOURS = np.array(
    [[77, 77, 82], [209, 214, 224], [237, 224, 199], [153, 115, 77], [250, 250, 250], [89, 115, 153]],
    dtype=np.uint8,
)
_HUMANS = np.array([[38, 77, 191], [204, 97, 13], [34, 139, 34], [148, 0, 211]], dtype=np.uint8)
_CELL = 16


class KitchenParallelEnv(ParallelEnv):
    """A kitchen for several humans as a PettingZoo parallel environment (see the module)."""

    metadata = {"name": "adviser_kitchen_v0", "render_modes": ["ansi", "rgb_array"], "is_parallelizable": True}

    def __init__(
        self,
        scenario: Any = "burger-duo",
        condition: str = "least-limiting",
        priority: str = "nearest",
        duty: str | None = None,
        max_steps: int = 300,
        violation_penalty: float = 1.0,
        reset_on_violation: bool = True,
        render_mode: str | None = None,
    ) -> None:
        _check_render_mode(render_mode, self.metadata["render_modes"])
        self.tables = _tables(scenario)
        self.condition = condition
        self.render_mode = render_mode
        self._core = CrowdCore(
            self.tables,
            condition,
            int(max_steps),
            float(violation_penalty),
            priority=priority,
            duty=duty,
            reset_on_violation=reset_on_violation,
        )
        width, height, trays, humans = self._core.dims
        self.possible_agents = [f"human_{h}" for h in range(humans)]
        self.agents: list[str] = []
        self._index = {a: h for h, a in enumerate(self.possible_agents)}
        self._obs = np.zeros((humans, self._core.observation_width), dtype=np.int64)
        self._rewards = np.zeros(humans, dtype=np.float64)
        self._actions = np.zeros(humans, dtype=np.int64)
        self._rng = np.random.default_rng()
        cell = spaces.MultiDiscrete([width, height])
        flags = spaces.Box(0, 1, shape=(trays,), dtype=np.int64)
        top = max(width, height, trays + 2)
        high = np.tile(np.array([width - 1, height - 1, trays + 1], dtype=np.int64), (max(humans - 1, 0), 1))
        self._observation_space = spaces.Dict(
            {
                "human": cell,
                "human_reach": spaces.Discrete(trays + 2),
                "robot": spaces.MultiDiscrete([width, height]),
                "robot_reach": spaces.Discrete(trays + 2),
                "others": spaces.Box(0, high if humans > 1 else top, shape=(humans - 1, 3), dtype=np.int64),
                "human_inventory": flags,
                "robot_inventory": spaces.Box(0, 1, shape=(trays,), dtype=np.int64),
                "forbidden": spaces.Box(0, 1, shape=(trays,), dtype=np.int64),
                "encouraged": spaces.Box(0, 1, shape=(trays,), dtype=np.int64),
                "advised_move": spaces.Discrete(6),
            }
        )
        self._trays = trays
        self._humans = humans

    @functools.lru_cache(maxsize=None)  # noqa: B019 - one space object per agent, as PettingZoo asks
    def observation_space(self, agent: str) -> spaces.Space:
        self._check_agent(agent)
        return self._observation_space

    @functools.lru_cache(maxsize=None)  # noqa: B019
    def action_space(self, agent: str) -> spaces.Space:
        self._check_agent(agent)
        return spaces.Discrete(5)

    def _check_agent(self, agent: str) -> None:
        if agent not in self._index:
            raise ValueError(f"agent {agent!r}: expected one of {self.possible_agents}")

    def _observation(self, h: int) -> dict[str, Any]:
        row = self._obs[h].copy()
        t, k = self._trays, self._humans
        o = 6 + 3 * (k - 1)
        return {
            "human": row[0:2],
            "human_reach": int(row[2]),
            "robot": row[3:5],
            "robot_reach": int(row[5]),
            "others": row[6:o].reshape(k - 1, 3),
            "human_inventory": row[o : o + t],
            "robot_inventory": row[o + t : o + 2 * t],
            "forbidden": row[o + 2 * t : o + 3 * t],
            "encouraged": row[o + 3 * t : o + 4 * t],
            "advised_move": int(row[o + 4 * t]),
        }

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
            session_seed = int(seed)
            for i, a in enumerate(self.possible_agents):
                self.action_space(a).seed(seed + i)
        else:
            session_seed = int(self._rng.integers(0, 2**53))
        options = options or {}
        self._core.reset(
            session_seed,
            self._obs,
            session_id=str(options.get("session_id", "pettingzoo")),
            participant_ids=options.get("participant_ids"),
        )
        self.agents = list(self.possible_agents)
        observations = {a: self._observation(h) for h, a in enumerate(self.agents)}
        return observations, {a: {} for a in self.agents}

    def step(self, actions: dict[str, Any]):
        if not self.agents:
            raise RuntimeError("the episode is over: call reset()")
        for a in actions:
            self._check_agent(a)
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"no action for {missing}: every agent acts in every step")
        for h, a in enumerate(self.possible_agents):
            self._actions[h] = int(actions[a])
        # The core checks each action's range (a ValueError naming the human).
        truncated = self._core.step(self._actions, self._obs, self._rewards)
        agents = self.agents
        observations = {a: self._observation(self._index[a]) for a in agents}
        rewards = {a: float(self._rewards[self._index[a]]) for a in agents}
        terminations = {a: False for a in agents}
        truncations = {a: bool(truncated) for a in agents}
        infos = {a: {} for a in agents}
        if truncated:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def log(self) -> str:
        """The episode's session log (JSON lines, with an end line), as ``adviser simulate --logs`` writes it."""
        return self._core.log()

    def results(self) -> list[dict[str, Any]]:
        """Each human's results of the episode so far (steps, violations, burgers, advice followed, ...)."""
        return self._core.results()

    def state(self) -> np.ndarray:
        """Every agent's observation row, stacked (humans x width)."""
        return self._obs.copy()

    def render(self):
        if self.render_mode == "ansi":
            return self._core.render()
        if self.render_mode == "rgb_array":
            grid = np.array(self._core.grid(), dtype=np.int64)
            img = np.zeros(grid.shape + (3,), dtype=np.uint8)
            plain = grid < len(_COLOURS)
            img[plain] = _COLOURS[grid[plain]]
            people = ~plain
            img[people] = _HUMANS[(grid[people] - 10) % len(_HUMANS)]
            return np.kron(img, np.ones((_CELL, _CELL, 1), dtype=np.uint8))
        return None

    def close(self) -> None:
        pass


def parallel_env(scenario: Any = "burger-duo", **kwargs: Any) -> KitchenParallelEnv:
    """A parallel environment of ``scenario`` (a shipped id, a scenario file's path, TOML text or Tables)."""
    return KitchenParallelEnv(scenario, **kwargs)


def env(scenario: Any = "burger-duo", **kwargs: Any):
    """The same environment as an AEC environment (PettingZoo's ``parallel_to_aec``)."""
    return parallel_to_aec(parallel_env(scenario, **kwargs))
