import os

import pytest
from hypothesis import settings

# CI machines are 2 cores shared with other work: no wall-clock deadlines on property tests.
settings.register_profile("nss", deadline=None, max_examples=60)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "nss"))


@pytest.fixture(scope="session")
def params():
    from nss_gym.params import IsolatorParams

    return IsolatorParams()


@pytest.fixture(scope="session", autouse=True)
def sb3_logs_in_pytest_tmp(tmp_path_factory):
    """SB3's logger makes a /tmp/SB3-<date> folder for every model that learns without a log folder; the tests'
    go to pytest's own temporary folder instead (inherited by the CLIs and workers the tests start)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3-logs")))
        yield
