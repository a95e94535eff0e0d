"""Type stubs of the Rust core (`adviser._adviser`)."""

import os
from typing import Callable, Any, Iterable, Optional, Union

import numpy as np
import numpy.typing as npt

__version__: str

class FormulaError(ValueError):
    """An LTLf formula that does not parse."""
    line: int
    column: int
    message: str
    caret: str

class ScenarioError(ValueError):
    """A scenario that cannot be used (line and column 0: the whole scenario)."""
    file: str
    line: int
    column: int
    message: str

class TablesError(ValueError):
    """Tables that cannot be read: not tables JSON, another version, or a content hash mismatch."""

class LogError(ValueError):
    """A session log that cannot be read or does not belong to the tables."""

class ReplayMismatch(Exception):
    """A replayed step differs from the log."""
    step: int
    field: str
    expected: str
    found: str

class Dfa:
    """The minimal DFA of an LTLf formula."""
    @staticmethod
    def from_formula(text: str) -> "Dfa": ...
    @property
    def states(self) -> int: ...
    @property
    def initial(self) -> int: ...
    @property
    def accepting(self) -> list[int]: ...
    @property
    def propositions(self) -> list[str]: ...
    def step(self, state: int, valuation: Union[int, Iterable[str]]) -> int: ...
    def to_dot(self) -> str: ...
    def to_json(self) -> str: ...

class Tables:
    """Synthesized advice tables."""
    @staticmethod
    def from_json(text: str) -> "Tables": ...
    @property
    def summary(self) -> dict[str, Any]: ...
    @property
    def content_hash(self) -> str: ...
    @property
    def scenario(self) -> str: ...
    @property
    def humans(self) -> int: ...
    @property
    def human_propositions(self) -> list[str]: ...
    def to_json(self) -> str: ...
    def strategy(self, robot_state: int, dfa_state: int) -> Optional[dict[str, Any]]: ...
    def advice(self, robot_state: int, dfa_state: int) -> Optional[dict[str, Any]]: ...

class Session:
    """One participant's kitchen session."""
    def __init__(
        self,
        tables: Tables,
        condition: str,
        seed: int,
        *,
        step_ms: Optional[int] = ...,
        fade_ms: Optional[int] = ...,
        duration_s: Optional[int] = ...,
        reset_on_violation: Optional[bool] = ...,
        violation: Optional[str] = ...,
        participant_id: Optional[str] = ...,
    ) -> None: ...
    def step(self, input: str) -> Optional[dict[str, Any]]: ...
    def view(self) -> dict[str, Any]: ...
    def log(self) -> str: ...
    def result(self) -> dict[str, Any]: ...
    @property
    def steps(self) -> int: ...

class KitchenCore:
    """The Gymnasium environments' Rust core (see adviser.gym)."""
    def __init__(
        self,
        tables: Tables,
        condition: str,
        num_envs: int,
        max_steps: int,
        violation_penalty: float,
        reset_on_violation: bool = ...,
    ) -> None: ...
    @property
    def observation_width(self) -> int: ...
    @property
    def dims(self) -> tuple[int, int, int, int]: ...
    @property
    def num_envs(self) -> int: ...
    def reset(self, i: int, seed: int, obs: npt.NDArray[np.int64]) -> None: ...
    def step(self, i: int, action: int, obs: npt.NDArray[np.int64]) -> tuple[float, bool]: ...
    def step_all(
        self,
        actions: npt.NDArray[np.int64],
        seeds: npt.NDArray[np.uint64],
        done: npt.NDArray[np.bool_],
        obs: npt.NDArray[np.int64],
        rewards: npt.NDArray[np.float64],
        truncated: npt.NDArray[np.bool_],
    ) -> None: ...
    def observe(self, i: int, obs: npt.NDArray[np.int64]) -> None: ...
    def render(self, i: int) -> str: ...

class CrowdCore:
    """The PettingZoo environment's Rust core (see adviser.pettingzoo): one
    session of a kitchen for several humans, one observation row per human."""
    def __init__(
        self,
        tables: Tables,
        condition: str,
        max_steps: int,
        violation_penalty: float,
        *,
        priority: str = ...,
        duty: Optional[str] = ...,
        reset_on_violation: bool = ...,
    ) -> None: ...
    @property
    def humans_count(self) -> int: ...
    @property
    def observation_width(self) -> int: ...
    @property
    def dims(self) -> tuple[int, int, int, int]: ...
    @property
    def steps(self) -> int: ...
    def reset(
        self,
        seed: int,
        obs: npt.NDArray[np.int64],
        session_id: str = ...,
        participant_ids: Optional[list[str]] = ...,
    ) -> None: ...
    def step(self, actions: npt.NDArray[np.int64], obs: npt.NDArray[np.int64], rewards: npt.NDArray[np.float64]) -> bool: ...
    def log(self) -> str: ...
    def results(self) -> list[dict[str, Any]]: ...
    def render(self) -> str: ...
    def grid(self) -> list[list[int]]: ...

def log_episodes(tables: Tables, log_text: str, violation_penalty: float = ...) -> list[dict[str, Any]]: ...
def scenarios() -> list[str]: ...
def scenario_text(name: str) -> str: ...
def synthesize(scenario: Union[str, os.PathLike[str]]) -> Tables: ...
class CrowdSession:
    """A session of several humans and one robot (lockstep, advice split per human)."""
    def __init__(
        self,
        tables: Tables,
        condition: str,
        seed: int,
        *,
        priority: str = ...,
        duty: str | None = ...,
        participant_ids: Optional[list[str]] = ...,
    ) -> None: ...
    def step(self, inputs: list[str]) -> Optional[dict[str, Any]]: ...
    def view(self) -> dict[str, Any]: ...
    def log(self) -> str: ...
    def results(self) -> list[dict[str, Any]]: ...
    @property
    def humans(self) -> int: ...
    @property
    def steps(self) -> int: ...

def replay(log_text: str, tables: Tables) -> dict[str, Any]: ...
def replay_crowd(log_text: str, tables: Tables) -> list[dict[str, Any]]: ...
def simulate_crowd(
    tables: Tables,
    condition: str,
    bots: Optional[list[str]],
    sessions: int,
    seed: int,
    *,
    steps: Optional[int] = ...,
    priority: str = ...,
    duty: str | None = ...,
    policies: Optional[list[Callable[[dict[str, Any]], Union[int, str]]]] = ...,
    logs: bool = ...,
) -> list[dict[str, Any]]: ...
def simulate(
    tables: Tables,
    condition: str,
    bot: str | None,
    participants: int,
    seed: int,
    *,
    steps: Optional[int] = ...,
    policy: Callable[[dict[str, Any]], int | str] | None = ...,
    logs: bool = ...,
) -> list[dict[str, Any]]:
    """Simulated participants, as `adviser simulate` runs them.

    `bot` plays them, or `policy`: a callable that gets each step's
    observation (the keys of `adviser.gym.KitchenEnv`'s, as ints and lists
    of ints) and returns an action (0 up, 1 down, 2 left, 3 right, 4 wait)
    or its name. `logs=True` adds each session's log as `"log"` (JSON
    lines that `adviser replay` replays).
    """
