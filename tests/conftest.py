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
