"""Issue 17, recorded flights: the 8 flights of the independent flexible simulator with the
manoeuvre late in the record (2.2-3.7 s of 4 s); the flights, generator and checks are those of
``test_flight_diagnosis_independent.py`` (its docstring), which runs the 8 early ones, so that
``--dist loadgroup`` runs the two halves side by side."""
from __future__ import annotations

import pytest

from test_flight_diagnosis_independent import (
    LATE_FLIGHTS,
    check_closer_to_the_truth,
    check_median_gain,
    check_none_wrong,
    check_parameters,
    diagnosed,
)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    return diagnosed(LATE_FLIGHTS, tmp_path_factory.mktemp("flex_indep_late"))


@pytest.mark.slow
def test_none_of_the_8_late_flights_wrong(results):
    check_none_wrong(results)


@pytest.mark.slow
def test_median_heldout_gain_on_late_flights_with_an_effect(results):
    check_median_gain(results, 7)


@pytest.mark.slow
def test_parameters_of_the_late_flights(results):
    check_parameters(results)


@pytest.mark.slow
def test_late_flights_diagnosed_closer_to_the_noise_free_truth(results):
    check_closer_to_the_truth(results)
