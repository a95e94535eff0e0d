"""adviser: assume-guarantee task planning with a human in the loop.

The same Rust core as the ``adviser`` command line (no second
implementation): LTLf formulas to minimal DFAs, synthesis of the weakest
sufficient safety and a minimal fairness assumption with the robot's
strategy and advice, kitchen sessions with the study's rules, replay, and
simulated participants. ``adviser.gym`` has Gymnasium environments (install
the ``gym`` extra).

>>> import adviser
>>> t = adviser.synthesize("burger-study")
>>> t.summary["fairness_edges"]
1
>>> s = adviser.Session(t, "least-limiting", seed=7)
>>> s.step("left")["human_move"]
{'move': 'left'}
"""

from ._adviser import (
    CrowdCore,
    CrowdSession,
    Dfa,
    FormulaError,
    KitchenCore,
    LogError,
    ReplayMismatch,
    ScenarioError,
    Session,
    Tables,
    TablesError,
    __version__,
    replay,
    log_episodes,
    replay_crowd,
    scenario_text,
    scenarios,
    simulate,
    simulate_crowd,
    synthesize,
)

CONDITIONS = ("least-limiting", "next-move", "no-advice", "text", "light", "sound")
"""The study conditions (the paper's three, then advice in words)."""

__all__ = [
    "CONDITIONS",
    "CrowdCore",
    "CrowdSession",
    "Dfa",
    "FormulaError",
    "KitchenCore",
    "LogError",
    "ReplayMismatch",
    "ScenarioError",
    "Session",
    "Tables",
    "TablesError",
    "__version__",
    "replay",
    "log_episodes",
    "replay_crowd",
    "scenario_text",
    "scenarios",
    "simulate",
    "simulate_crowd",
    "synthesize",
]
