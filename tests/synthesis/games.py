"""Random small turn games (≤ 60 states), seeded, and a brute-force reachability solver."""

from __future__ import annotations

import random

from avtest.synthesis.game import TurnGame


def random_game(seed: int, progress: bool = True) -> TurnGame:
    """A random game with 2..6 system and 2..10 tester states (at most 60 states)."""
    rng = random.Random(seed)
    a = rng.randint(2, 6)
    b = rng.randint(2, min(10, 60 // a))
    systems, testers = list(range(a)), [f"t{i}" for i in range(b)]
    sys_moves = {
        (s, t): rng.sample(systems, rng.randint(1, min(3, a))) for s in systems for t in testers
    }
    test_moves = {
        (s, t): rng.sample(testers, rng.randint(1, min(3, b))) for s in systems for t in testers
    }
    goal = {(s, t) for s in systems for t in testers if rng.random() < 0.12}
    avoid = {(s, t) for s in systems for t in testers if rng.random() < 0.1} - goal
    prog = {(s, t) for s in systems for t in testers if rng.random() < 0.5}
    initial = (rng.choice(systems), rng.choice(testers))
    return TurnGame(
        systems,
        testers,
        initial,
        lambda s, t: sys_moves[(s, t)],
        lambda s, t: test_moves[(s, t)],
        lambda s, t: (s, t) in goal,
        lambda s, t: (s, t) in avoid,
        progress=(lambda s, t: (s, t) in prog) if progress else None,
    )


def attractor(game: TurnGame) -> set:
    """States from which the testers force reaching a goal (no assumption on the system): the
    classic attractor, computed by brute-force iteration over the move functions."""
    states = [(s, t) for s in game.system_states for t in game.tester_states]
    win = {v for v in states if game.goal(*v)}
    while True:
        new = set(win)
        for s, t in states:
            if (s, t) in win:
                continue
            if all(
                any(not game.avoid(s2, t2) and (s2, t2) in win for t2 in game.tester_moves(s2, t))
                for s2 in game.system_moves(s, t)
            ):
                new.add((s, t))
        if new == win:
            return win
        win = new
