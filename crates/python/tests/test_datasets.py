"""Study exports as Minari datasets: a real study server filled by `adviser
loadtest` (one-human sessions, and a room study), its `study.sqlite` and
`sessions.json?log=true` exports, one dataset per condition that
`minari.load_dataset` reads back, and the oracle that each episode's actions,
re-run in the environment from the session's seed, reproduce its
observations. Bad exports are `adviser.datasets.ExportError`s."""

import json
import pathlib
import re
import subprocess
import time
import urllib.request

import numpy as np
import pytest

minari = pytest.importorskip("minari")
pytest.importorskip("h5py")

import adviser  # noqa: E402
import adviser.datasets as datasets  # noqa: E402
from adviser.gym import KitchenEnv  # noqa: E402
from adviser.pettingzoo import parallel_env  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[3]


def serve(adviser_bin, tmp, study):
    """Start `adviser serve` for `study` (TOML text); its base URL, token and process."""
    (tmp / "study.toml").write_text(study)
    srv = subprocess.Popen(
        [adviser_bin, "serve", "--study", str(tmp / "study.toml"), "--data", str(tmp / "data"), "--bind",
         "127.0.0.1:0", "--scenarios", str(ROOT / "assets/scenarios")],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
    )
    deadline = time.time() + 60
    out = ""
    while time.time() < deadline:
        line = srv.stdout.readline()
        out += line
        m = re.search(r"researcher page: (http://[0-9.:]+)/researcher", line)
        if m:
            token = (tmp / "data" / "researcher-token").read_text().strip()
            return m.group(1), token, srv
        if srv.poll() is not None:
            break
    srv.kill()
    raise RuntimeError(f"adviser serve did not start: {out}")


def fetch(url, token, path):
    req = urllib.request.Request(url, headers={"Authorization": f"Bearer {token}"})
    with urllib.request.urlopen(req, timeout=60) as r:
        path.write_bytes(r.read())
    return path


STUDY = """id = "ds"
title = "Datasets"
scenario = "burger-study"
conditions = ["least-limiting", "no-advice"]
duration_s = 30
consent = "I agree."
sessions_per_minute = 0
"""


@pytest.fixture(scope="module")
def exports(adviser_bin, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("export")
    url, token, srv = serve(adviser_bin, tmp, STUDY)
    try:
        subprocess.run([adviser_bin, "loadtest", "--url", url, "--participants", "12", "--concurrency", "6", "--json"],
                       check=True, capture_output=True, timeout=300)
        sqlite = fetch(f"{url}/api/export/study.sqlite", token, tmp / "study.sqlite")
        js = fetch(f"{url}/api/export/sessions.json?log=true", token, tmp / "sessions.json")
        plain = fetch(f"{url}/api/export/sessions.json", token, tmp / "no-logs.json")
    finally:
        srv.terminate()
        srv.wait(timeout=30)
    return {"sqlite": sqlite, "json": js, "plain": plain}


@pytest.fixture()
def minari_home(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    return tmp_path / "minari"


@pytest.mark.parametrize("kind", ["sqlite", "json"])
def test_an_export_becomes_one_dataset_per_condition_whose_episodes_replay_in_the_environment(exports, minari_home, kind):
    out = datasets.from_export(exports[kind], author="adviser tests")
    assert sorted(out) == ["adviser/burger-study/least-limiting-v0", "adviser/burger-study/no-advice-v0"]
    episodes = 0
    for dataset_id in out:
        ds = minari.load_dataset(dataset_id)
        condition = dataset_id.split("/")[-1][: -len("-v0")]
        for ep in ds.iterate_episodes():
            episodes += 1
            assert ep.truncations[-1] and not ep.terminations.any()
            env = KitchenEnv(condition=condition)
            obs, _ = env.reset(options={"session_seed": int(ep.infos["seed"][0])})
            for t, a in enumerate(ep.actions):
                for key, value in obs.items():
                    assert np.array_equal(np.asarray(value), ep.observations[key][t]), (dataset_id, ep.id, t, key)
                obs, reward, _, _, _ = env.step(int(a))
                assert reward == ep.rewards[t]
            for key, value in obs.items():
                assert np.array_equal(np.asarray(value), ep.observations[key][len(ep.actions)])
        assert ds.recover_environment().spec.kwargs["condition"] == condition
    assert episodes == 12, "every participant's session, pilot-free"


def test_the_two_exports_give_the_same_episodes(exports, minari_home):
    a = {k: minari.load_dataset(k) for k in datasets.from_export(exports["sqlite"], namespace="a")}
    b = {k: minari.load_dataset(k) for k in datasets.from_export(exports["json"], namespace="b")}
    for key in a:
        other = b[key.replace("a/", "b/", 1)]
        ea = sorted((int(e.infos["seed"][0]), e.actions.tolist()) for e in a[key].iterate_episodes())
        eb = sorted((int(e.infos["seed"][0]), e.actions.tolist()) for e in other.iterate_episodes())
        assert ea == eb


def test_room_sessions_give_one_episode_per_seat(adviser_bin, tmp_path, minari_home):
    study = STUDY.replace('"burger-study"', '"burger-duo"').replace('["least-limiting", "no-advice"]', '["least-limiting"]')
    study += "humans = 2\nlobby_timeout_s = 2\n"
    url, token, srv = serve(adviser_bin, tmp_path, study)
    try:
        subprocess.run([adviser_bin, "loadtest", "--url", url, "--humans", "2", "--rooms", "2", "--participants", "4",
                        "--think-ms", "0", "--json"], check=True, capture_output=True, timeout=300)
        sqlite = fetch(f"{url}/api/export/study.sqlite", token, tmp_path / "rooms.sqlite")
    finally:
        srv.terminate()
        srv.wait(timeout=30)
    out = datasets.from_export(sqlite)
    ds = minari.load_dataset("adviser/burger-duo/least-limiting-v0")
    assert list(out) == ["adviser/burger-duo/least-limiting-v0"]
    episodes = list(ds.iterate_episodes())
    assert len(episodes) == 4 and sorted(int(e.infos["seat"][0]) for e in episodes) == [0, 0, 1, 1]
    # Each seat's observations are the PettingZoo environment's for that human.
    by_seed = {}
    for e in episodes:
        by_seed.setdefault(int(e.infos["seed"][0]), {})[int(e.infos["seat"][0])] = e
    for seed, seats in by_seed.items():
        env = parallel_env("burger-duo", condition="least-limiting")
        obs, _ = env.reset(seed=seed)
        assert np.array_equal(obs["human_0"]["others"], seats[0].observations["others"][0])
        assert np.array_equal(obs["human_1"]["human"], seats[1].observations["human"][0])


def test_bad_exports_are_clear_errors(exports, minari_home, tmp_path):
    with pytest.raises(datasets.ExportError, match="no session logs: export sessions.json with \\?log=true"):
        datasets.from_export(exports["plain"])
    with pytest.raises(datasets.ExportError, match="no such file"):
        datasets.from_export(tmp_path / "gone.sqlite")
    (tmp_path / "junk.json").write_text("{not json")
    with pytest.raises(datasets.ExportError, match="not a sessions.json export"):
        datasets.from_export(tmp_path / "junk.json")
    datasets.from_export(exports["json"])
    with pytest.raises(datasets.ExportError, match="exists"):
        datasets.from_export(exports["json"])
    datasets.from_export(exports["json"], overwrite=True)
    # A tampered log names its session and step.
    rows = json.loads(exports["json"].read_text())
    rows[0]["log"][3] = rows[0]["log"][3].replace('"state_hash":"', '"state_hash":"0')
    (tmp_path / "tampered.json").write_text(json.dumps(rows))
    with pytest.raises(adviser.LogError, match="session .*step 2"):
        datasets.from_export(tmp_path / "tampered.json", overwrite=True)
    with pytest.raises(ValueError, match="session_seed"):
        KitchenEnv().reset(options={"session_seed": -1})


def test_pilot_sessions_are_left_out_unless_asked(exports, minari_home, tmp_path):
    rows = json.loads(exports["json"].read_text())
    for r in rows:
        r["pilot"] = "True"
    (tmp_path / "pilots.json").write_text(json.dumps(rows))
    with pytest.raises(datasets.ExportError, match="include_pilot"):
        datasets.from_export(tmp_path / "pilots.json")
    out = datasets.from_export(tmp_path / "pilots.json", include_pilot=True, namespace="pilots")
    assert sum(minari.load_dataset(k).total_episodes for k in out) == len(rows)

