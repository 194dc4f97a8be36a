"""Dynamic test agents (Sec. 4.7): MILP-AGENT, the agent's GR(1) game, Algorithm 4.2, the runner.

The agent problems of campaigns/problems (Exp. 4.9–4.11 from the thesis's experiment code)
synthesize and certify; the agent's strategy is checked against (g5)–(g7) read directly off R(q) and T (not through the game
encoding) on every state a correct system can lead it to; 100 seeded random correct systems and
the re-synthesizing GR(1) system pass every check of the runner.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from avtest.cli import main
from avtest.errors import CampaignError, Infeasible
from avtest.synthesis import agent as agents
from avtest.synthesis.agent import solve_agent, static_area
from avtest.synthesis.agent_runner import run_agent_test
from avtest.synthesis.flow import solve_flow
from avtest.synthesis.problem import load_problem
from avtest.synthesis.product import build_product_graphs
from avtest.synthesis.transition_system import from_grid

from .instances import random_instance

PROBLEMS = Path(__file__).resolve().parents[2] / "campaigns" / "problems"
AGENT_PROBLEMS = ["exp-4-9-agent-row", "exp-4-10-agent-patrol", "exp-4-11-agent-cross"]


_SOLVED: dict[str, tuple] = {}


def solve_problem(stem: str) -> tuple:
    """(problem, pg, result or the Infeasible raised, rounds) of a shipped agent problem, solved
    once per test session (our branching problem takes about half a minute)."""
    if stem not in _SOLVED:
        problem = load_problem(PROBLEMS / f"{stem}.toml")
        pg = build_product_graphs(problem.ts, problem.phi_sys, problem.phi_test)
        rounds: list = []
        try:
            result = solve_agent(pg, problem.agent, progress=rounds.append)
        except Infeasible as e:
            result = e
        _SOLVED[stem] = (problem, pg, result, rounds)
    return _SOLVED[stem]


@pytest.fixture(scope="module", params=AGENT_PROBLEMS)
def solved(request):
    problem, pg, result, _ = solve_problem(request.param)
    return request.param, problem, pg, result


def test_agent_problems_synthesize_and_certify(solved):
    name, problem, pg, result = solved
    assert result.certificate.holds, result.certificate.problems
    assert result.flow.flow >= 1 and result.flow.n_cuts >= 1
    # every cut is either a static obstacle (static area, 4.20) or in the agent's R(q) (4.22)
    static = static_area(problem.ts, problem.agent)
    for k in result.flow.cuts:
        tr = pg.G.transition(k)
        q = pg.history(pg.G.edges[k][0])
        assert tr in static or tr in result.game.reactive[q]
    assert set(result.static_obstacles) <= static
    if name == "exp-4-11-agent-cross":  # as in the thesis: the agent alone, no static obstacle
        assert result.static_obstacles == [] and result.flow.flow == 2
        assert result.flow.n_cuts == 8 and result.n_excluded >= 1


def test_agent_strategy_meets_g5_g6_g7_on_every_reachable_state(solved):
    _, problem, pg, result = solved
    ts, agent = problem.ts, problem.agent
    names = [f"q{i}" for i in range(pg.b_pi.n_states)]
    reactive = {names[q]: cut for q, cut in result.game.reactive.items()}
    table = result.controller_table()
    assert table
    start = result.strategy.initial({"node": pg.source})[0]["tester"]
    assert start in agent.start
    for row in table:
        s, q, place = row["system"], row["history"], row["tester"]
        cut = reactive.get(q, frozenset())
        assert place in agent.places
        assert ts.position(s) != place  # (g5), (a5)
        for t in ts.successors(s):
            if t == s:
                continue
            blocked = ts.position(t) == place
            assert blocked == ((s, t) in cut), (s, q, place, t)  # (g6) and (g7)
        for s_next, place_next in row["next"].items():
            assert place_next in agent.successors(place)  # (g2)
            assert ts.position(s_next) != place_next  # (g5)
            assert ts.position(s_next) != place  # (a5): the system never moves onto the agent


def test_random_correct_systems_pass_every_check(solved):
    _, _, _, result = solved
    for seed in range(100):
        run = run_agent_test(result, "random", seed)
        assert run.ok, (seed, run.problems())


def test_resynthesizing_gr1_system_passes_every_check(solved):
    _, _, _, result = solved
    run = run_agent_test(result, "gr1", 0)
    assert run.ok, run.problems()
    assert run.testers[0] in result.game.agent.start


def test_gr1_system_is_blocked_and_replans_in_the_cross_experiment():
    problem = load_problem(PROBLEMS / "exp-4-11-agent-cross.toml")
    pg = build_product_graphs(problem.ts, problem.phi_sys, problem.phi_test)
    result = solve_agent(pg, problem.agent)
    run = run_agent_test(result, "gr1", 0)
    assert run.ok and run.resyntheses >= 1  # as in Fig. 4.31: blocked, re-synthesized
    visited = {problem.ts.label(s) for s in run.trace}
    assert frozenset({"I1"}) in visited and frozenset({"I2"}) in visited


def test_static_area_is_the_moves_into_places_the_agent_cannot_occupy():
    ts = from_grid("S.T\n...")
    agent = agents.tester_on_grid(ts, ["1,1"], ["2,1"])
    area = static_area(ts, agent)
    assert area == {(u, v) for u, v in ts.transitions if u != v and v != "1,1"}


def test_state_penalty_keeps_flow_and_cut_count(tmp_path):
    """Lemma 4.10: (4.21) only orders the cut sets of maximum flow and fewest cuts."""
    checked = 0
    for seed in range(60):
        ts, phi_sys, phi_test, mode, static = random_instance(seed)
        try:
            pg = build_product_graphs(ts, phi_sys, phi_test)
            plain = solve_flow(pg, mode, static)
        except Exception:
            continue
        with_penalty = solve_flow(pg, mode, static, state_penalty=True)
        assert (with_penalty.flow, with_penalty.n_cuts) == (plain.flow, plain.n_cuts), seed
        heads = {pg.G.edges[k][1] for k in with_penalty.cuts}
        assert len(heads) <= len({pg.G.edges[k][1] for k in plain.cuts}), seed
        checked += 1
    assert checked >= 20


def test_unrealizable_agent_ends_infeasible_with_c_ex(capsys, tmp_path):
    path = PROBLEMS / "agent-unreachable.toml"
    problem = load_problem(path)
    pg = build_product_graphs(problem.ts, problem.phi_sys, problem.phi_test)
    with pytest.raises(Infeasible, match=r"\|C_ex\| = [1-9]"):
        solve_agent(pg, problem.agent)
    code = main(["synth", str(path), "--json"])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("error: ") and "infeasible" in err
    assert "|C_ex|" in err


def test_synth_agent_json_and_plot(capsys, tmp_path):
    plot = tmp_path / "agent.png"
    path = PROBLEMS / "exp-4-11-agent-cross.toml"
    code = main(["synth", str(path), "--json", "--plot", str(plot)])
    out, err = capsys.readouterr()
    assert code == 0, err
    data = json.loads(out)
    assert data["mode"] == "agent" and data["certificate"]["holds"]
    assert data["n_excluded"] >= 1 and data["tester_strategy"]["start"] == "2,2"
    assert data["tester_strategy"]["states"] == len(data["tester_strategy"]["table"])
    assert set(data["times"]) >= {"graph", "opt", "controller"}
    assert data["agent_reactive_map"]
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    code = main(["synth", str(path)])
    out, _ = capsys.readouterr()
    assert code == 0 and "test agent: realizable after excluding" in out and "R(q" in out


@pytest.mark.parametrize(
    "tester, message",
    [
        ('cells = ["1,1"]\npark = ["0,1"]', "park cell '0,1' is a cell the system can enter"),
        ('cells = ["5,5"]\npark = ["2,1"]', "cell '5,5' is a wall or outside the grid"),
        ('park = ["2,1"]', "needs cells"),
        ('cells = ["1,1"]\npark = ["2,1"]\nblock_budget = 0', "block_budget"),
        ('cells = ["1,1"]\npark = ["2,1"]\nmoves = "6"', 'moves must be "4", "8" or a list'),
        ('cells = ["1,1"]\npark = ["2,1"]\nmoves = [["1,1"]]', "list of [from, to] cell pairs"),
        ('cells = ["1,1"]\npark = ["2,1"]\nmoves = [["1,1", "0,0"]]', "'0,0' is not one of its"),
    ],
)
def test_bad_tester_sections_name_file_and_line(tmp_path, tester, message):
    path = tmp_path / "p.toml"
    path.write_text(
        '[problem]\nmode = "agent"\n[system]\ngrid = """\nS.T\n..a\n"""\n'
        'labels = { a = ["I"] }\nobjective = "F goal"\n[test]\nobjective = "F I"\n'
        f"[tester]\n{tester}\n"
    )
    with pytest.raises(CampaignError) as e:
        load_problem(path)
    text = e.value.one_line()
    assert message in text and f"{path}:" in text


def test_agent_mode_needs_a_tester(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text(
        '[problem]\nmode = "agent"\n[system]\ngrid = "S.T"\nobjective = "F goal"\n'
        '[test]\nobjective = "F goal"\n'
    )
    with pytest.raises(CampaignError, match=r"needs a \[tester\] section"):
        load_problem(path)


@pytest.mark.parametrize("budget", [1, 2])
def test_g8_bounds_the_turns_on_a_blocking_place(budget):
    """(g8): from a state with ``held = budget`` on a blocking place, every agent move leaves."""
    import dataclasses

    problem = load_problem(PROBLEMS / "exp-4-11-agent-cross.toml")
    pg = build_product_graphs(problem.ts, problem.phi_sys, problem.phi_test)
    result = solve_agent(pg, problem.agent)
    agent = dataclasses.replace(
        problem.agent, block=frozenset({"2,2"}), block_budget=budget, _succ={}
    )
    game = agents.agent_game(pg, agent, result.game.reactive, result.static_obstacles).game
    longest = 0
    for s in range(game.n_states):
        st = game.state(s)
        for h in range(game.half_start[s], game.half_start[s + 1]):
            for t in game.succ[game.succ_start[h] : game.succ_start[h + 1]]:
                nxt = game.state(int(t))
                if nxt["tester"] == "2,2":
                    assert nxt["held"] == (st["held"] + 1 if st["tester"] == "2,2" else 1)
                    assert nxt["held"] <= budget
                    longest = max(longest, nxt["held"])
                else:
                    assert nxt["held"] == 0
    assert longest == budget


@pytest.mark.parametrize("stem", ["exp-4-9-agent-row", "exp-4-11-agent-cross"])
def test_one_place_at_a_time_loses_no_answer(stem, monkeypatch):
    """The agent blocks one place at a time: with those constraints MILP-AGENT reaches the same
    flow and cut count as without them, and its answers never ask for two places at a node
    (on the two problems that solve in a second)."""
    problem, pg, result, _ = solve_problem(stem)
    static = static_area(problem.ts, problem.agent) & problem.ts.harness
    cliques = agents.one_place_at_a_time(pg, static)
    cuts = set(result.flow.cuts)
    for edges in cliques:
        places = {pg.ts.position(pg.G.transition(k)[1]) for k in edges}
        assert len(places) >= 2 and len({pg.G.edges[k][0] for k in edges}) == 1
        assert len({pg.ts.position(pg.G.transition(k)[1]) for k in edges if k in cuts}) <= 1
    monkeypatch.setattr(agents, "one_place_at_a_time", lambda pg, static: [])
    plain = solve_agent(pg, problem.agent)
    assert (plain.flow.flow, plain.flow.n_cuts) == (result.flow.flow, result.flow.n_cuts)
    assert plain.n_excluded >= result.n_excluded


def test_cut_sets_sharing_an_unrealizable_core_are_unrealizable(monkeypatch):
    """The generalized counterexample of Algorithm 4.2 loses no answer: cut sets that decide the
    harness edges out of the core's nodes as an unrealizable answer did (anything elsewhere:
    random, 25 per core) give unrealizable agent games too, checked by solving each game."""
    import random

    from avtest.synthesis.gr1 import solve_gr1

    problem = load_problem(PROBLEMS / "exp-4-11-agent-cross.toml")
    pg = build_product_graphs(problem.ts, problem.phi_sys, problem.phi_test)
    cores = []
    real_core = agents.unrealizable_core

    def recording(ag, solution):
        core = real_core(ag, solution)
        cores.append((ag, core))
        return core

    monkeypatch.setattr(agents, "unrealizable_core", recording)
    solve_agent(pg, problem.agent)
    assert len(cores) >= 2  # its first answers are unrealizable
    G = pg.G
    static = static_area(problem.ts, problem.agent) & problem.ts.harness
    harness = sorted(pg.harness_edges)
    rng = random.Random(7)
    for ag, core in cores[:3]:
        cut_transitions = set(ag.obstacles)
        cut_reactive = {(q, tr) for q, trs in ag.reactive.items() for tr in trs}
        pinned_static = {G.transition(k) for u in core for k in G.out[u]} & static
        free = [k for k in harness if G.edges[k][0] not in core]
        free_static = sorted({G.transition(k) for k in free} & static - pinned_static)
        free_reactive = [k for k in free if G.transition(k) not in static]
        assert free_static or free_reactive  # the core leaves something to vary
        for _ in range(25):
            obstacles = set(cut_transitions)
            for tr in free_static:
                if rng.random() < 0.3:
                    obstacles ^= {tr}
            reactive_cuts = set(cut_reactive)
            for k in free_reactive:
                if rng.random() < 0.3:
                    reactive_cuts ^= {(pg.history(G.edges[k][0]), G.transition(k))}
            reactive: dict[int, set] = {}
            for q, tr in reactive_cuts:
                reactive.setdefault(q, set()).add(tr)
            game = agents.agent_game(
                pg, problem.agent, {q: frozenset(v) for q, v in reactive.items()}, obstacles
            ).game
            assert not solve_gr1(game).realizable


def test_exp_4_9_from_its_original_definition_matches_tables_a4_a5():
    problem = load_problem(PROBLEMS / "exp-4-9-agent-row.toml")
    pg = build_product_graphs(problem.ts, problem.phi_sys, problem.phi_test)
    result = solve_agent(pg, problem.agent)
    sizes = pg.sizes()
    assert (sizes["T"], sizes["G"]) == ([26, 80], [196, 604])  # Table A.4
    assert (result.flow.flow, result.flow.n_cuts) == (1, 3)  # Table A.5
    # the agent walks up its column only: every move of the agent is one of the listed moves
    agent = problem.agent
    assert set(agent.successors("4,2")) == {"4,2", "3,2"}
    assert set(agent.successors("-1,2")) == {"-1,2"}


def test_explicit_tester_moves_are_directed(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text(
        '[problem]\nmode = "agent"\n[system]\ngrid = """\nS.T\n..a\n"""\n'
        'labels = { a = ["I"] }\nobjective = "F goal"\n[test]\nobjective = "F I"\n'
        '[tester]\ncells = ["1,1", "1,0"]\npark = ["2,1"]\n'
        'moves = [["2,1", "1,1"], ["1,1", "1,0"], ["1,0", "1,0"]]\n'
    )
    agent = load_problem(path).agent
    assert set(agent.successors("2,1")) == {"2,1", "1,1"}
    assert set(agent.successors("1,1")) == {"1,1", "1,0"}
    assert set(agent.successors("1,0")) == {"1,0"}


def test_every_shipped_agent_problem_ends_within_20_rounds():
    """Algorithm 4.2 with generalized counterexamples: every agent problem of campaigns/problems
    ends (an answer or a proof that none exists) within 20 rounds; our harder problem (two visits,
    a branching agent; one exact cut set per round had no answer after 44 minutes) included."""
    from avtest.synthesis.agent import AgentRound

    files = [p for p in sorted(PROBLEMS.glob("*.toml")) if 'mode = "agent"' in p.read_text()]
    assert len(files) >= 5
    for path in files:
        _, _, result, rounds = solve_problem(path.stem)
        assert all(isinstance(r, AgentRound) for r in rounds)
        if isinstance(result, Infeasible):
            assert path.stem == "agent-unreachable"
        else:
            assert result.certificate.holds and rounds[-1].outcome == "realizable"
            assert result.n_excluded == sum(r.outcome != "dead ends" for r in rounds[:-1])
        assert 1 <= len(rounds) <= 20, (path.stem, len(rounds))
        # the rounds' answers only get worse: lower flow, or more cuts at the same flow
        for a, b in zip(rounds, rounds[1:]):
            assert (b.flow, -b.cuts) <= (a.flow, -a.cuts), path.stem
