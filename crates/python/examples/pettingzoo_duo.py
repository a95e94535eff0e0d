"""Two learning humans in the burger-duo kitchen (PettingZoo's parallel API).

Each agent here is a simple rule: follow the next-move advice when there is
one, else act at random. Run: python crates/python/examples/pettingzoo_duo.py
"""

import numpy as np

from adviser.pettingzoo import parallel_env

env = parallel_env("burger-duo", condition="next-move", max_steps=300, render_mode="ansi")
observations, infos = env.reset(seed=42)
rng = np.random.default_rng(0)
totals = {agent: 0.0 for agent in env.possible_agents}
while env.agents:
    actions = {}
    for agent, obs in observations.items():
        advised = obs["advised_move"]
        actions[agent] = advised if advised < 5 else int(rng.integers(5))
    observations, rewards, terminations, truncations, infos = env.step(actions)
    for agent, r in rewards.items():
        totals[agent] += r
print(env.render())
print("rewards:", totals)
print("per human:", [(r["participant_id"], r["burgers"], r["violations"]) for r in env.results()])
# The episode is a session log that `adviser replay` checks.
print(env.log().splitlines()[0][:120], "...")
