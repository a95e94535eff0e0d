"""The binding against the command line and its own contracts: DFAs, synthesis,
tables, sessions, replay and simulation; bad input raises the documented
exception, never a Rust panic."""

import json
import subprocess

import pytest

import adviser
from conftest import ROOT


def test_dfa_from_formula_steps_by_names_and_bitmasks():
    d = adviser.Dfa.from_formula("F (a && X b)")
    assert d.propositions == ["a", "b"]
    assert d.states == 3 and d.initial == 0 and len(d.accepting) == 1
    # Trace semantics: a then b is accepted, b then a is not.
    q = d.step(d.step(d.initial, {"a"}), {"b"})
    assert q in d.accepting
    assert d.step(d.step(d.initial, 0b10), 0b01) not in d.accepting
    assert d.step(d.initial, frozenset(["a"])) == d.step(d.initial, 0b01)
    assert d.to_dot().startswith("digraph")
    j = json.loads(d.to_json())
    assert j["propositions"] == ["a", "b"]


def test_dfa_matches_the_command_line(adviser_bin):
    formula = "G (req -> F grant) && F done"
    d = adviser.Dfa.from_formula(formula)
    out = subprocess.run([adviser_bin, "dfa", formula, "--json"], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout)["states"] == d.states


def test_bad_formulas_raise_formula_error_with_a_caret():
    with pytest.raises(adviser.FormulaError) as e:
        adviser.Dfa.from_formula("F (a && b) && (c")
    err = e.value
    assert (err.line, err.column) == (1, 17)
    assert "expected ')'" in err.message
    assert err.caret.splitlines()[-1].endswith("^")
    assert isinstance(err, ValueError)
    with pytest.raises(adviser.FormulaError):
        adviser.Dfa.from_formula("")
    with pytest.raises(adviser.FormulaError):
        adviser.Dfa.from_formula("G (a U")


def test_bad_valuations_raise_value_or_type_errors():
    d = adviser.Dfa.from_formula("F a")
    with pytest.raises(ValueError):
        d.step(0, {"nope"})
    with pytest.raises(ValueError):
        d.step(0, 0b100)
    with pytest.raises(ValueError):
        d.step(99, 0)
    with pytest.raises(TypeError):
        d.step(0, "a")


@pytest.mark.parametrize("name", adviser.scenarios())
def test_summary_equals_adviser_synth_json(name, adviser_bin):
    t = adviser.synthesize(name)
    path = ROOT / "assets" / "scenarios" / f"{name}.toml"
    out = subprocess.run([adviser_bin, "synth", str(path), "--json"], capture_output=True, text=True, check=True)
    cli = json.loads(out.stdout)
    ours = t.summary
    assert set(cli["timings_ms"]) == set(ours["timings_ms"])
    del cli["timings_ms"], ours["timings_ms"]
    assert ours == cli
    # The same tables, byte for byte, from a path and from the text.
    assert adviser.synthesize(path).to_json() == adviser.synthesize(path.read_text()).to_json() == t.to_json()


def test_tables_round_trip_and_a_changed_hash_is_refused(study):
    again = adviser.Tables.from_json(study.to_json())
    assert again.content_hash == study.content_hash and again.to_json() == study.to_json()
    assert "timings_ms" not in again.summary
    tampered = study.to_json().replace('"action":0', '"action":1', 1)
    with pytest.raises(adviser.TablesError):
        adviser.Tables.from_json(tampered)
    with pytest.raises(adviser.TablesError):
        adviser.Tables.from_json("{}")
    with pytest.raises(adviser.TablesError):
        adviser.Tables.from_json("not json")


def test_strategy_and_advice_lookups(study):
    s = study.strategy(0, 0)
    assert s["guarantee"] == "winning" and isinstance(s["name"], str)
    assert study.strategy(10_000, 0) is None
    # Every advice entry is found from its robot and DFA state when the strategy takes its action.
    found = 0
    tables = json.loads(study.to_json())
    by_state = {(e["robot"], e["dfa"]): e["action"] for e in tables["strategy"]}
    for a in tables["advice"]:
        if by_state.get((a["robot"], a["dfa"])) == a["action"]:
            got = study.advice(a["robot"], a["dfa"])
            assert got["forbidden"] == a.get("forbidden", []) and got["encouraged"] == a.get("encouraged", [])
            found += 1
    assert found > 0
    # The study's help request: come and help with the ketchup.
    helps = [study.advice(r, q) for (r, q) in by_state if study.advice(r, q)]
    assert any({"pos": ["ketchup_h"], "neg": []} in h["encouraged"] for h in helps)


def test_bad_scenarios_raise_scenario_error_with_file_line_column(tmp_path):
    with pytest.raises(adviser.ScenarioError) as e:
        adviser.synthesize('id = "x"\nformula = "F (salt_r &&"\n[mdp]\ninitial = "s0"\n')
    assert e.value.file == "<scenario>" and e.value.line >= 1
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'id = "b"\nformula = "F nope_r"\n[kitchen]\nmap = ["hH#", "...", "SP#", "...", "rR#"]\n'
        'robot_plate_from = [[1, 0]]\ntrays = [{ symbol = "S", ingredient = "salt" }, { symbol = "P", ingredient = "pepper" }]\n'
    )
    with pytest.raises(adviser.ScenarioError) as e:
        adviser.synthesize(bad)
    assert e.value.file == str(bad) and (e.value.line, e.value.column) == (2, 14)
    assert "nope_r" in str(e.value)
    with pytest.raises(ValueError):
        adviser.synthesize("no-such-file.toml")
    with pytest.raises(ValueError):
        adviser.scenario_text("no-such-scenario")


def test_a_session_steps_and_its_log_replays_here_and_with_adviser_replay(study, adviser_bin, tmp_path):
    s = adviser.Session(study, "least-limiting", 11, participant_id="py-1")
    moves = ["left", "left", "down", "up", "right", "down", "wait", "up", "left"] * 5
    records = [r for r in (s.step(m) for m in moves) if r is not None]
    assert records and records[0]["index"] == 0 and set(records[0]) >= {"human", "robot", "advice", "state_hash"}
    assert s.steps == len(records)
    assert s.view()["step"] == len(records)
    r = s.result()
    assert r["steps_taken"] == len(records) and r["participant_id"] == "py-1"
    log = s.log()
    assert adviser.replay(log, study) == r
    p = tmp_path / "py-1.jsonl"
    p.write_text(log)
    out = subprocess.run([adviser_bin, "replay", str(p), "--json"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["ok"] is True


def test_a_changed_log_raises_replay_mismatch(study):
    s = adviser.Session(study, "no-advice", 3)
    for m in ["left", "down", "up", "wait"]:
        s.step(m)
    lines = s.log().splitlines()
    step = json.loads(lines[2])
    step["human_burgers"] = 9
    lines[2] = json.dumps(step, separators=(",", ":"))
    with pytest.raises(adviser.ReplayMismatch) as e:
        adviser.replay("\n".join(lines) + "\n", study)
    assert (e.value.step, e.value.field, e.value.expected, e.value.found) == (1, "human_burgers", "9", "0")
    with pytest.raises(adviser.LogError):
        adviser.replay("not a log", study)


def test_sessions_take_every_condition_and_refuse_bad_arguments(study):
    for c in adviser.CONDITIONS:
        s = adviser.Session(study, c, 1, duration_s=60, reset_on_violation=False, violation="collision-only")
        assert s.step("wait") is not None
    with pytest.raises(ValueError):
        adviser.Session(study, "LeastLimiting", 1)
    with pytest.raises(ValueError):
        adviser.Session(study, "text", 1, violation="sometimes")
    s = adviser.Session(study, "text", 1)
    with pytest.raises(ValueError):
        s.step("jump")
    with pytest.raises(ValueError):
        adviser.Session(adviser.synthesize("door-mdp"), "least-limiting", 1)


def test_simulate_rows_equal_adviser_simulate_json(study, adviser_bin):
    path = ROOT / "assets" / "scenarios" / "burger-study.toml"
    for condition, bot in [("least-limiting", "compliant"), ("next-move", "nextmove-follower"), ("text", "compliance=0.5")]:
        rows = adviser.simulate(study, condition, bot, 4, 9)
        out = subprocess.run(
            [adviser_bin, "simulate", "--scenario", str(path), "--condition", condition, "--bot", bot,
             "--participants", "4", "--seed", "9", "--json"],
            capture_output=True, text=True, check=True,
        )
        assert rows == json.loads(out.stdout)["participants"]
    with pytest.raises(ValueError):
        adviser.simulate(study, "least-limiting", "sleepy", 1, 0)


def test_two_humans_step_replay_and_simulate_like_the_command_line(adviser_bin):
    duo = adviser.synthesize("burger-duo")
    assert duo.humans == 2
    assert [h["human"] for h in duo.summary["humans"]["per_human"]] == ["h1", "h2"]
    with pytest.raises(ValueError, match="CrowdSession"):
        adviser.Session(duo, "least-limiting", 1)
    s = adviser.CrowdSession(duo, "least-limiting", 5, priority="nearest")
    assert s.humans == 2
    v = s.view()
    assert len(v["humans"]) == 2 and len(v["advice"]) == 2
    for step in range(60):
        moves = [["down", "wait", "left", "right"][step % 4], ["down", "right", "wait", "left"][step % 3]]
        s.step(moves)
    assert s.steps > 0
    with pytest.raises(ValueError, match="2 humans"):
        s.step(["down"])
    results = adviser.replay_crowd(s.log(), duo)
    assert results == s.results() and len(results) == 2
    with pytest.raises(adviser.LogError, match="differs"):
        adviser.replay_crowd(s.log().replace('"reset":false', '"reset":true', 1), duo)
    # The same rows as `adviser simulate`.
    path = ROOT / "assets" / "scenarios" / "burger-duo.toml"
    for bots, priority in [(["compliant"], "nearest"), (["compliant", "random"], "alternate"), (["compliant"], "central")]:
        rows = adviser.simulate_crowd(duo, "least-limiting", bots, 3, 4, priority=priority)
        out = subprocess.run(
            [adviser_bin, "simulate", "--scenario", str(path), "--condition", "least-limiting", "--bot", ",".join(bots),
             "--participants", "3", "--seed", "4", "--priority", priority, "--json"],
            capture_output=True, text=True, check=True,
        )
        assert rows == json.loads(out.stdout)["participants"], priority
    with pytest.raises(ValueError, match="priority"):
        adviser.simulate_crowd(duo, "least-limiting", ["compliant"], 1, 0, priority="loudest")
    with pytest.raises(ValueError, match="3 bots for 2 humans"):
        adviser.simulate_crowd(duo, "least-limiting", ["compliant", "random", "ignorer"], 1, 0)


def test_two_humans_follow_their_own_next_moves_like_the_command_line(adviser_bin):
    duo = adviser.synthesize("burger-duo")
    assert duo.summary["next_move_planner"] == "bounded"
    s = adviser.CrowdSession(duo, "next-move", 3, priority="alternate")
    advice = s.view()["advice"]
    assert [a["kind"] for a in advice] == ["next-move", "next-move"]
    with pytest.raises(ValueError, match="duty"):
        adviser.CrowdSession(duo, "next-move", 3, duty="every")
    path = ROOT / "assets" / "scenarios" / "burger-duo.toml"
    rows = adviser.simulate_crowd(duo, "next-move", ["nextmove-follower"], 3, 4, priority="alternate")
    assert all(r["safety_violated"] == 0 and r["collisions"] == 0 and r["blocked"] == 0 for r in rows)
    assert all(r["human_burgers"] > 0 and r["duty"] == "nearest" for r in rows)
    out = subprocess.run(
        [adviser_bin, "simulate", "--scenario", str(path), "--condition", "next-move", "--bot", "nextmove-follower",
         "--participants", "3", "--seed", "4", "--priority", "alternate", "--json"],
        capture_output=True, text=True, check=True,
    )
    assert rows == json.loads(out.stdout)["participants"]


def test_next_move_without_a_plan_is_refused_not_run_without_advice(adviser_bin, tmp_path):
    # Regression: tables without a NextMove plan gave next-move sessions that showed no advice.
    out = tmp_path / "no-plan.json"
    path = ROOT / "assets" / "scenarios" / "burger-study.toml"
    subprocess.run([adviser_bin, "synth", str(path), "--no-next-move", "-o", str(out)], check=True, capture_output=True)
    t = adviser.Tables.from_json(out.read_text())
    for make in (
        lambda: adviser.Session(t, "next-move", 1),
        lambda: adviser.simulate(t, "next-move", "compliant", 2, 0),
        lambda: adviser.KitchenCore(t, "next-move", 1, 10, 1.0),
    ):
        with pytest.raises(ValueError, match="NextMove plan"):
            make()
    # The other conditions need no plan.
    adviser.Session(t, "least-limiting", 1)
