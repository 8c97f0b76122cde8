"""Fuzzed namelists: never a signal, a traceback or silence (benchmarks/fuzz_inputs.py runs more)."""

import random
from collections import Counter

import pytest

from conftest import solver_path
from fuzzing import check_api, check_cli, check_solver, mutate


@pytest.mark.slow
def test_mutated_namelists_get_a_result_or_one_line_from_every_front_door(tmp_path):
    rng = random.Random(20261214)
    seen = Counter()
    for i in range(100):
        data = mutate(rng)
        outcomes = (check_api(data), check_solver(solver_path(), data, tmp_path),
                    check_cli(data, tmp_path))
        # the two front doors read with one reader: they agree on what is bad input
        assert (outcomes[0] == "bad input") == (outcomes[1] == "bad input"), (data, outcomes)
        seen.update(outcomes)
    assert seen["bad input"] > 100 and seen["ran"] > 15, seen   # both kinds were exercised
