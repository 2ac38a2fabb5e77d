"""A pytest plugin for mutmut's stats run only (pyproject.toml's [tool.mutmut]
``pytest_add_cli_args_stats_run``; docs/testing.md, "Tenth pass").

mutmut learns which tests cover a function by crediting the functions called since the
last test's teardown to the test being torn down. A module- (or class-, session-)
scoped fixture is set up once, inside the first test that uses it: the functions it
calls are credited to that test alone, and a mutant in them is then run against that
test only, never against the fixture's other users (a false survivor where only a later
user would fail). Here each test is run as if it were the last one (``nextitem=None``):
every fixture is torn down after each test and set up again by the next one that uses
it, so each user's setup calls are credited to it. The mutant runs themselves keep
pytest's normal protocol (a fixture set up once per run)."""

import pytest
from _pytest.runner import runtestprotocol


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_protocol(item, nextitem):
    """pytest's own protocol (main's ``pytest_runtest_protocol``) with no next item."""
    item.ihook.pytest_runtest_logstart(nodeid=item.nodeid, location=item.location)
    runtestprotocol(item, nextitem=None)
    item.ihook.pytest_runtest_logfinish(nodeid=item.nodeid, location=item.location)
    return True
