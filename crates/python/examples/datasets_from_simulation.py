"""A study export as Minari datasets, and behaviour cloning's first step.

Simulated participants stand in for a real export here: their logs are
written as `sessions.json?log=true` would hold them, turned into one Minari
dataset per condition, and read back; how often the participants followed
the advice is counted from the episodes' infos.
Run: python crates/python/examples/datasets_from_simulation.py
"""

import json
import os
import tempfile

import minari

import adviser
import adviser.datasets

tables = adviser.synthesize("burger-study")
with tempfile.TemporaryDirectory() as tmp:
    os.environ["MINARI_DATASETS_PATH"] = os.path.join(tmp, "minari")
    export = []
    for condition in ["least-limiting", "no-advice"]:
        for row in adviser.simulate(tables, condition, "compliance=0.8", 20, 1, logs=True):
            export.append({"session": row["participant_id"], "participant_id": row["participant_id"],
                           "pilot": "False", "log": row["log"].splitlines()})
    path = os.path.join(tmp, "sessions.json")
    with open(path, "w") as f:
        json.dump(export, f)
    for dataset_id in adviser.datasets.from_export(path, author="example"):
        ds = minari.load_dataset(dataset_id)
        shown = followed = 0
        for ep in ds.iterate_episodes():
            shown += int(ep.infos["advice_shown"].sum())
            followed += int((ep.infos["advice_shown"] & ep.infos["followed"]).sum())
        print(f"{dataset_id}: {ds.total_episodes} episodes, {ds.total_steps} steps, advice followed {followed} of {shown}")
