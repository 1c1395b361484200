"""Every test carries exactly one tier marker (unit, loop, graph, slow; pytest.ini).

The first test checks every test collected in the session, before -m or -k deselect any (so
`make test`, any tier, or `pytest test -k one_tier` alone all check the whole suite). The others
check conftest.py's machinery for `make test`'s parallel pass: a DDS domain per xdist worker, the
longest tests first, and tests that share a module's run kept on one worker."""

import pytest

from conftest import (COLLECTED, HEAVY_FIRST, ROOT, TIERS, domain_for, heavy_rank,
                      shared_fixture_group, tier_problems)

pytestmark = pytest.mark.unit


class FakeItem:
    def __init__(self, *names):
        self.nodeid = f"test_x.py::{'_'.join(names) or 'none'}"
        self.marks = [pytest.mark.parametrize.mark] + [getattr(pytest.mark, n).mark for n in names]

    def iter_markers(self):
        return iter(self.marks)


def test_every_collected_test_has_exactly_one_tier():
    assert COLLECTED, "conftest.py did not see the collection"
    problems = tier_problems(COLLECTED)
    assert not problems, "\n".join(problems)


def test_a_test_without_a_tier_or_with_two_is_named():
    problems = tier_problems([FakeItem(), FakeItem("unit"), FakeItem("loop", "graph")])
    assert len(problems) == 2
    assert problems[0].startswith("test_x.py::none: tiers none")
    assert problems[1].startswith("test_x.py::loop_graph: tiers ['graph', 'loop']")
    assert set(TIERS) == {"unit", "loop", "graph", "slow"}


def test_each_xdist_worker_gets_its_own_domain_from_the_base():
    """conftest.domain_for: an explicit ROS_DOMAIN_ID is the base (worker gw0 and a run without
    xdist use it), each further worker the next one, always inside the safe 1-100."""
    assert domain_for({"ROS_DOMAIN_ID": "7"}, 12345) == 7
    assert domain_for({"ROS_DOMAIN_ID": "7", "PYTEST_XDIST_WORKER": "gw0"}, 1) == 7
    assert domain_for({"ROS_DOMAIN_ID": "7", "PYTEST_XDIST_WORKER": "gw1"}, 1) == 8
    assert domain_for({"ROS_DOMAIN_ID": "100", "PYTEST_XDIST_WORKER": "gw1"}, 1) == 1
    assert domain_for({}, 4321) == 22 and domain_for({"PYTEST_XDIST_WORKER": "gw3"}, 4321) == 25
    ids = {domain_for({"ROS_DOMAIN_ID": str(b), "PYTEST_XDIST_WORKER": f"gw{w}"}, 0)
           for b in range(0, 102) for w in range(2)}
    assert ids <= set(range(1, 101))


def test_every_heavy_first_prefix_names_a_test_file_and_function():
    """conftest.HEAVY_FIRST (the order make test's workers take the longest tests in) names test
    files and functions that exist; the rank puts them first, in its order."""
    for prefix in HEAVY_FIRST:
        file, _, function = prefix.partition("::")
        assert (ROOT / file).is_file(), prefix
        assert not function or f"def {function}(" in (ROOT / file).read_text(), prefix
    assert heavy_rank(HEAVY_FIRST[1] + "[table2]") == 1
    assert heavy_rank("test/test_tiers.py::test_x") == len(HEAVY_FIRST)


@pytest.fixture(scope="module")
def shared_run():
    return object()


def test_a_test_sharing_a_module_fixture_joins_its_modules_group(request, shared_run):
    assert shared_fixture_group(request.node) == "test_tiers"
    if getattr(request.config.option, "loadgroup", False):  # what xdist's scheduler reads
        assert request.node.nodeid.endswith("@test_tiers")


def test_a_test_without_a_shared_fixture_has_no_group(request, tmp_path):
    assert shared_fixture_group(request.node) is None


def test_every_serial_test_is_in_a_file_make_test_finds_it_in():
    """make test's serial pass collects only the files that name ``mark.serial`` (grep in the
    Makefile), so a serial test marked any other way would run in neither pass."""
    makefile = (ROOT / "Makefile").read_text()
    assert 'grep -l "mark\\.serial" test/test_*.py' in makefile
    for item in COLLECTED:
        if item.get_closest_marker("serial"):
            assert "mark.serial" in item.path.read_text(), item.nodeid
            assert item.path.name.startswith("test_") and item.path.parent == ROOT / "test"
