"""HIL checks run on every target: with --qddhand=... on that one; without it on both the
simulated hand and the virtual hand (the firmware behind pseudo-terminals), as CI does."""


def pytest_generate_tests(metafunc):
    if "qddhand_target" in metafunc.fixturenames and not metafunc.config.getoption("qddhand"):
        metafunc.parametrize("qddhand_target", ["sim", "virtual"])
