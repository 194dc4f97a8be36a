"""GR(1) games: the winning region against an independent parity-game solver (Zielonka's
recursive algorithm with attractors), and strategies that keep winning."""

from __future__ import annotations

import random

import numpy as np
import pytest

from avtest.errors import SynthesisError
from avtest.synthesis.gr1 import GR1Game, GR1Strategy, safety_counterexample, solve_gr1


def random_game(rng: random.Random, n_env_goals: int, n_sys_goals: int) -> GR1Game:
    ka, kb = rng.randint(1, 6), rng.randint(1, 6)
    while ka * kb > 60:
        ka, kb = rng.randint(1, 6), rng.randint(1, 6)
    env_moves = {}
    sys_moves = {}
    for a in range(ka):
        for b in range(kb):
            xs = [x for x in range(ka) if rng.random() < 0.5] or (
                [rng.randrange(ka)] if rng.random() < 0.9 else []
            )
            env_moves[(a, b)] = xs
            for x in xs:
                sys_moves[(a, b, x)] = [y for y in range(kb) if rng.random() < 0.4]
    env_goal_sets = [
        {(a, b) for a in range(ka) for b in range(kb) if rng.random() < 0.4}
        for _ in range(n_env_goals)
    ]
    sys_goal_sets = [
        {(a, b) for a in range(ka) for b in range(kb) if rng.random() < 0.3}
        for _ in range(n_sys_goals)
    ]
    return GR1Game(
        {"a": range(ka)},
        {"b": range(kb)},
        env_next=lambda s: [{"a": x} for x in env_moves[(s["a"], s["b"])]],
        sys_next=lambda s, x: [{"b": y} for y in sys_moves[(s["a"], s["b"], x["a"])]],
        env_justice=[lambda s, g=g: (s["a"], s["b"]) in g for g in env_goal_sets],
        sys_justice=[lambda s, g=g: (s["a"], s["b"]) in g for g in sys_goal_sets],
    )


# --- an independent solver: max-parity game on the explicit arena, Zielonka's algorithm ------


def parity_winning(game: GR1Game) -> np.ndarray:
    """States from which the system wins, via a 3-priority parity game with a goal counter."""
    m = max(1, len(game.sys_justice))
    sys_goals = game.sys_justice or [np.ones(game.n_states, dtype=bool)]
    env_goal = game.env_justice[0] if game.env_justice else np.ones(game.n_states, dtype=bool)
    assert len(game.env_justice) <= 1
    vertices, owner, prio, succ = {}, {}, {}, {}

    def env_vertex(s, c):
        v = ("e", s, c)
        if v in vertices:
            return v
        vertices[v] = True
        owner[v] = 1  # the environment moves
        progress = bool(sys_goals[c][s])
        prio[v] = 2 if progress else (1 if env_goal[s] else 0)
        c2 = (c + 1) % m if progress else c
        out = []
        for h in range(game.half_start[s], game.half_start[s + 1]):
            hv = ("s", h, c2)
            out.append(hv)
        succ[v] = out
        for h in range(game.half_start[s], game.half_start[s + 1]):
            hv = ("s", h, c2)
            if hv not in vertices:
                vertices[hv] = True
                owner[hv] = 0
                prio[hv] = 0
                succ[hv] = [
                    ("e", int(t), c2)
                    for t in game.succ[game.succ_start[h] : game.succ_start[h + 1]]
                ]
                for w in succ[hv]:
                    env_vertex(w[1], w[2])
        return v

    for s in range(game.n_states):
        env_vertex(s, 0)
    vs = set(vertices)
    # a player stuck without a move loses: remove both attractors of dead ends first
    lost0 = attractor(vs, owner, succ, {v for v in vs if owner[v] == 0 and not succ[v]}, 1)
    won0 = attractor(
        vs - lost0, owner, succ, {v for v in vs - lost0 if owner[v] == 1 and not succ[v]}, 0
    )
    win0 = won0 | zielonka(vs - lost0 - won0, owner, prio, succ)
    return np.array([("e", s, 0) in win0 for s in range(game.n_states)])


def attractor(vs, owner, succ, target, player):
    attr = set(target)
    changed = True
    while changed:
        changed = False
        for v in vs:
            if v in attr:
                continue
            out = [w for w in succ[v] if w in vs]
            if owner[v] == player:
                ok = any(w in attr for w in out)
            else:
                ok = all(w in attr for w in out)  # (a dead end of the opponent counts as attracted)
            if ok:
                attr.add(v)
                changed = True
    return attr


def zielonka(vs, owner, prio, succ):
    """Vertices won by player 0 (the system) in a max-parity game; dead ends lose for their owner."""
    if not vs:
        return set()
    p = max(prio[v] for v in vs)
    player = p % 2  # the player who likes priority p
    top = {v for v in vs if prio[v] == p}
    a = attractor(vs, owner, succ, top, player)
    rest = vs - a
    w0 = zielonka(rest, owner, prio, succ)
    w_opp = (rest - w0) if player == 0 else w0
    if not w_opp:
        return set(vs) if player == 0 else set()
    b = attractor(vs, owner, succ, w_opp, 1 - player)
    w0b = zielonka(vs - b, owner, prio, succ)
    return w0b if player == 0 else w0b | b


@pytest.mark.parametrize("seed", range(60))
def test_winning_region_matches_parity_solver(seed):
    rng = random.Random(seed)
    game = random_game(rng, n_env_goals=seed % 2, n_sys_goals=1 + seed % 3)
    solution = solve_gr1(game)
    assert np.array_equal(solution.winning, parity_winning(game)), seed


@pytest.mark.parametrize("seed", range(30))
def test_strategy_stays_winning_and_reaches_goals(seed):
    rng = random.Random(1000 + seed)
    while True:  # the first random game of this seed's sequence with a winning state
        game = random_game(rng, n_env_goals=0, n_sys_goals=2)
        solution = solve_gr1(game)
        if solution.winning.any():
            break
    strategy = GR1Strategy_for(solution)
    s = int(np.flatnonzero(solution.winning)[0])
    state, memory = game.state(s), 0
    visits = [0, 0]
    for _ in range(300):
        lo, hi = game.half_start[s], game.half_start[s + 1]
        if lo == hi:
            break  # the environment has no move: it lost
        x = game.xs[int(game.half_x[rng.randrange(lo, hi)])]
        state, memory = strategy.move(state, x, memory)
        s = game.index(state)
        assert solution.winning[s]
        for j, goal in enumerate(game.sys_justice):
            visits[j] += bool(goal[s])
    else:
        assert min(visits) > 0  # without environment goals, every system goal keeps coming


def GR1Strategy_for(solution):
    return GR1Strategy(solution)  # from the winning states, whether or not every start wins


def test_unrealizable_and_initial_conditions():
    # the environment can always flip a; the system must match it the step after: impossible
    game = GR1Game(
        {"a": [0, 1]},
        {"b": [0, 1]},
        sys_trans=lambda s, x, y: y["b"] == s["a"],
        sys_justice=[lambda s: s["a"] == s["b"]],
        env_justice=[],
    )
    sol = solve_gr1(game)
    assert not sol.realizable and not sol.winning.any()
    with pytest.raises(SynthesisError, match="unrealizable"):
        sol.strategy()
    # with the system reading the environment's move it wins
    game = GR1Game(
        {"a": [0, 1]},
        {"b": [0, 1]},
        sys_trans=lambda s, x, y: y["b"] == x["a"],
        sys_justice=[lambda s: s["a"] == s["b"]],
        sys_init=lambda x, y: x["a"] == y["b"],
    )
    sol = solve_gr1(game)
    assert sol.realizable and sol.winning.all()
    strat = sol.strategy()
    state, mem = strat.initial({"a": 1})
    assert state == {"a": 1, "b": 1}
    state, mem = strat.move(state, {"a": 0}, mem)
    assert state == {"a": 0, "b": 0}


def test_environment_justice_excuses_the_system():
    # the system can reach its goal only while the environment visits its own goal
    game = GR1Game(
        {"e": [0, 1]},
        {"p": [0, 1, 2]},
        sys_trans=lambda s, x, y: y["p"] == min(s["p"] + 1, 2) if x["e"] == 1 else y["p"] == s["p"],
        sys_justice=[lambda s: s["p"] == 2],
        env_justice=[lambda s: s["e"] == 1],
    )
    assert solve_gr1(game).winning.all()
    no_assumption = GR1Game(
        {"e": [0, 1]},
        {"p": [0, 1, 2]},
        sys_trans=lambda s, x, y: y["p"] == min(s["p"] + 1, 2) if x["e"] == 1 else y["p"] == s["p"],
        sys_justice=[lambda s: s["p"] == 2],
    )
    w = solve_gr1(no_assumption).winning
    # without the assumption only the goal itself wins (the environment may never let it move)
    assert [no_assumption.state(int(i))["p"] for i in np.flatnonzero(w)] == [2, 2]


def _env_wins_by(cx, game) -> bool:
    """The environment's strategy ``cx`` wins outright: the states it reaches are closed under the
    system's answers to its moves, and no play loops (every play ends where the system has no
    answer)."""
    states = {int(s) for s in cx.states}
    move = dict(zip((int(s) for s in cx.states), (int(x) for x in cx.env_moves)))
    succ = {}
    for s in states:
        hs = [
            h
            for h in range(game.half_start[s], game.half_start[s + 1])
            if game.half_x[h] == move[s]
        ]
        if len(hs) != 1:
            return False  # not a move the environment has here
        h = hs[0]
        succ[s] = [int(t) for t in game.succ[game.succ_start[h] : game.succ_start[h + 1]]]
        if not set(succ[s]) <= states:
            return False
    colour = dict.fromkeys(states, 0)  # depth-first search for a cycle

    def cyclic(s):
        colour[s] = 1
        for t in succ[s]:
            if colour[t] == 1 or (colour[t] == 0 and cyclic(t)):
                return True
        colour[s] = 2
        return False

    return not any(colour[s] == 0 and cyclic(s) for s in states)


@pytest.mark.parametrize("seed", range(40))
def test_safety_counterexample_is_a_winning_environment_strategy(seed):
    rng = random.Random(5000 + seed)
    game = random_game(rng, n_env_goals=seed % 2, n_sys_goals=0)
    solution = solve_gr1(game)
    if solution.realizable:
        with pytest.raises(SynthesisError, match="realizable"):
            safety_counterexample(solution)
        return
    cx = safety_counterexample(solution)
    assert len(cx.states) and not solution.winning[cx.states].any()
    # it starts where the game starts: every initial state of some losing initial valuation
    assert any(game.sys_init[s] for s in cx.states)
    assert _env_wins_by(cx, game)


def test_safety_counterexample_needs_a_game_without_system_justice():
    game = GR1Game(
        {"a": [0, 1]},
        {"b": [0, 1]},
        sys_trans=lambda s, x, y: y["b"] == s["a"],
        sys_justice=[lambda s: s["a"] == s["b"]],
    )
    with pytest.raises(SynthesisError, match="without system justice"):
        safety_counterexample(solve_gr1(game))
