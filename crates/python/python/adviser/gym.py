"""Gymnasium environments over adviser's kitchen: the agent is the human.

``KitchenEnv`` is one kitchen session per episode; ``KitchenVecEnv`` steps
``num_envs`` of them in one call into preallocated NumPy arrays, with the
GIL released while Rust steps them (split over the machine's cores). The
rules, the robot and the advice are the study's, from the same Rust core as
the game and the command line.

Actions (``Discrete(5)``): 0 up, 1 down, 2 left, 3 right, 4 wait. Pressing
towards a tray or the plate reaches into it; a reach withdraws by itself on
the next step (any action then is the withdrawal); a move off the floor is a
wait. Observations (a ``Dict``): ``human`` and ``robot`` cells (x, y),
``human_reach`` and ``robot_reach`` (0 nothing, 1 the plate, 2 + t tray t),
both inventories (one flag per tray), and the advice shown for the coming
step over the human propositions (``Tables.human_propositions``):
``forbidden`` and ``encouraged`` flags (under ``sound`` what is heard: only
the forbidden trays one key away, and the trays called to), and
``advised_move`` (the NextMove advice as an action, 5 when none). Reward: +1 per burger the human delivers,
``-violation_penalty`` per violation. Episodes never terminate; they are
truncated after ``max_steps`` steps (300, the study's 120 s).
"""

from __future__ import annotations

from typing import Any

import numpy as np

try:
    import gymnasium as gym
    from gymnasium import spaces
    from gymnasium.vector import VectorEnv
    from gymnasium.vector.utils import batch_space
except ImportError as e:  # pragma: no cover - depends on the environment
    raise ImportError("adviser.gym needs gymnasium: pip install 'adviser[gym]'") from e

from . import KitchenCore, Tables, synthesize

__all__ = ["KitchenEnv", "KitchenVecEnv"]

if "adviser/Kitchen-v0" not in gym.registry:
    # gymnasium.make("adviser/Kitchen-v0", ...) and gymnasium.make_vec(...)
    gym.register(
        id="adviser/Kitchen-v0",
        entry_point="adviser.gym:KitchenEnv",
        vector_entry_point="adviser.gym:KitchenVecEnv",
    )

_TABLES: dict[str, Tables] = {}


def _tables(scenario: Any) -> Tables:
    """Tables for a shipped scenario id, a scenario path or TOML text (cached), or Tables as they are."""
    if isinstance(scenario, Tables):
        return scenario
    key = str(scenario)
    if key not in _TABLES:
        _TABLES[key] = synthesize(scenario)
    return _TABLES[key]


def _check_render_mode(render_mode: str | None, modes: list[str]) -> None:
    """A ValueError for a render mode the environment does not have."""
    if render_mode is not None and render_mode not in modes:
        raise ValueError(f"render_mode {render_mode!r}: expected one of {modes}")


def _observation_space(core: KitchenCore) -> spaces.Dict:
    width, height, trays, humans = core.dims
    cell = spaces.MultiDiscrete([width, height])
    flags = lambda n: spaces.Box(0, 1, shape=(n,), dtype=np.int64)  # noqa: E731
    return spaces.Dict(
        {
            "human": cell,
            "human_reach": spaces.Discrete(trays + 2),
            "robot": spaces.MultiDiscrete([width, height]),
            "robot_reach": spaces.Discrete(trays + 2),
            "human_inventory": flags(trays),
            "robot_inventory": flags(trays),
            "forbidden": flags(humans),
            "encouraged": flags(humans),
            "advised_move": spaces.Discrete(6),
        }
    )


def _fields(core: KitchenCore) -> list[tuple[str, Any]]:
    """Where each observation key lives in a row of the flat buffer (a slice, or an index for scalars)."""
    _, _, t, h = core.dims
    b = 6 + 2 * t
    return [
        ("human", slice(0, 2)),
        ("human_reach", 2),
        ("robot", slice(3, 5)),
        ("robot_reach", 5),
        ("human_inventory", slice(6, 6 + t)),
        ("robot_inventory", slice(6 + t, b)),
        ("forbidden", slice(b, b + h)),
        ("encouraged", slice(b + h, b + 2 * h)),
        ("advised_move", b + 2 * h),
    ]


class KitchenEnv(gym.Env):
    """One kitchen session per episode; the agent plays the human.

    ``scenario``: a shipped scenario id (``adviser.scenarios()``), a path, TOML
    text, or ``Tables``. ``condition``: ``least-limiting``, ``next-move``,
    ``no-advice``, ``text``, ``light`` or ``sound`` (what advice the
    observation carries and which violation rule counts). ``reset(seed=...)`` gives identical episodes for
    the same seed and actions.
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 2.5}

    def __init__(
        self,
        scenario: Any = "burger-study",
        condition: str = "least-limiting",
        max_steps: int = 300,
        violation_penalty: float = 1.0,
        reset_on_violation: bool = True,
        render_mode: str | None = None,
    ) -> None:
        _check_render_mode(render_mode, self.metadata["render_modes"])
        self.tables = _tables(scenario)
        self.condition = condition
        self.render_mode = render_mode
        self._core = KitchenCore(self.tables, condition, 1, max_steps, float(violation_penalty), reset_on_violation)
        self._buf = np.zeros(self._core.observation_width, dtype=np.int64)
        self._fields = _fields(self._core)
        self._f = [i for _, i in self._fields]
        self.observation_space = _observation_space(self._core)
        self.action_space = spaces.Discrete(5)

    def _obs(self) -> dict[str, Any]:
        b = self._buf.copy()
        f = self._f
        return {
            "human": b[f[0]],
            "human_reach": int(b[f[1]]),
            "robot": b[f[2]],
            "robot_reach": int(b[f[3]]),
            "human_inventory": b[f[4]],
            "robot_inventory": b[f[5]],
            "forbidden": b[f[6]],
            "encouraged": b[f[7]],
            "advised_move": int(b[f[8]]),
        }

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """A new episode. ``options={"session_seed": s}`` starts the session
        with generator seed ``s`` exactly (a recorded session's, as in
        ``adviser.datasets``); otherwise it is drawn from ``seed``."""
        super().reset(seed=seed)
        session_seed = (options or {}).get("session_seed")
        if session_seed is None:
            session_seed = int(self.np_random.integers(0, 2**63))
        elif not isinstance(session_seed, (int, np.integer)) or not 0 <= int(session_seed) < 2**64:
            raise ValueError(f"session_seed {session_seed!r}: expected a whole number from 0 to 2**64 - 1")
        self._core.reset(0, int(session_seed), self._buf)
        return self._obs(), {}

    def step(self, action):
        # The core checks the range (a ValueError for anything but 0 to 4).
        reward, truncated = self._core.step(0, int(action), self._buf)
        return self._obs(), reward, False, truncated, {}

    def render(self):
        if self.render_mode == "ansi":
            return self._core.render(0)
        return None


class KitchenVecEnv(VectorEnv):
    """``num_envs`` kitchen sessions stepped in one call (Gymnasium's vector API).

    Observations are a ``Dict`` of batched arrays (first axis the environment),
    written by Rust into one preallocated buffer; with ``copy=False`` they are
    views of it that the next step overwrites. An environment whose episode
    was truncated is reset on the next call (Gymnasium's next-step autoreset).
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 2.5, "autoreset_mode": None}

    def __init__(
        self,
        num_envs: int,
        scenario: Any = "burger-study",
        condition: str = "least-limiting",
        max_steps: int = 300,
        violation_penalty: float = 1.0,
        reset_on_violation: bool = True,
        copy: bool = True,
        render_mode: str | None = None,
    ) -> None:
        try:
            from gymnasium.vector import AutoresetMode

            self.metadata = {**self.metadata, "autoreset_mode": AutoresetMode.NEXT_STEP}
        except ImportError:  # gymnasium 1.0 has only next-step autoreset
            pass
        self.num_envs = int(num_envs)
        self.tables = _tables(scenario)
        self.render_mode = render_mode
        self.copy = copy
        self._core = KitchenCore(
            self.tables, condition, self.num_envs, max_steps, float(violation_penalty), reset_on_violation
        )
        n, w = self.num_envs, self._core.observation_width
        self._obs_buf = np.zeros((n, w), dtype=np.int64)
        self._rewards = np.zeros(n, dtype=np.float64)
        self._terminated = np.zeros(n, dtype=np.bool_)
        self._truncated = np.zeros(n, dtype=np.bool_)
        self._done = np.zeros(n, dtype=np.bool_)
        self._seeds = np.zeros(n, dtype=np.uint64)
        self._fields = _fields(self._core)
        self.single_observation_space = _observation_space(self._core)
        self.observation_space = batch_space(self.single_observation_space, n)
        self.single_action_space = spaces.Discrete(5)
        self.action_space = spaces.MultiDiscrete(np.full(n, 5))

    def _obs(self) -> dict[str, np.ndarray]:
        b = self._obs_buf.copy() if self.copy else self._obs_buf
        return {k: b[:, i] for k, i in self._fields}

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        if isinstance(seed, (list, tuple, np.ndarray)):
            seeds = [int(s) for s in seed]
            if len(seeds) != self.num_envs:
                raise ValueError(f"{len(seeds)} seeds for {self.num_envs} environments")
            super().reset(seed=seeds[0])
        else:
            super().reset(seed=seed)
            seeds = [int(s) for s in self.np_random.integers(0, 2**63, size=self.num_envs)]
        for i, s in enumerate(seeds):
            self._core.reset(i, s, self._obs_buf[i])
        self._done[:] = False
        return self._obs(), {}

    def step(self, actions):
        a = np.asarray(actions, dtype=np.int64).reshape(self.num_envs)
        if self._done.any():
            self._seeds[:] = self.np_random.integers(0, 2**63, size=self.num_envs, dtype=np.uint64)
        self._core.step_all(a, self._seeds, self._done, self._obs_buf, self._rewards, self._truncated)
        rewards = self._rewards.copy() if self.copy else self._rewards
        truncated = self._truncated.copy() if self.copy else self._truncated
        return self._obs(), rewards, self._terminated.copy(), truncated, {}

    def render(self):
        if self.render_mode == "ansi":
            return [self._core.render(i) for i in range(self.num_envs)]
        return None
