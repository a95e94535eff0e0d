"""Python policies play both humans of burger-duo in the simulator.

Both humans follow their next-move advice (a wait when there is none); then
human 2 ignores it and always waits, which under next-move counts as a
violation every step (and resets the kitchen for both). The rows are
`adviser simulate`'s; each session's log replays.
Run: python crates/python/examples/policies_duo.py
"""

import adviser

duo = adviser.synthesize("burger-duo")


def follower(obs):
    return obs["advised_move"] if obs["advised_move"] < 5 else "wait"


def idler(obs):
    return "wait"


for name, policies in [("both follow", [follower]), ("human 2 idles", [follower, idler])]:
    rows = adviser.simulate_crowd(duo, "next-move", None, 3, 1, policies=policies, logs=True)
    print(name)
    for r in rows:
        print(" ", r["session_id"], "human", r["human"], "burgers", r["human_burgers"], "violations", r["safety_violated"])
    print("  every log replays:", all(adviser.replay_crowd(r["log"], duo) for r in rows[::2]))
