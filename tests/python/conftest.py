import os

import numpy as np
import pytest

import quadrobust


@pytest.fixture
def params():
    return quadrobust.QuadrotorParams()


@pytest.fixture
def plant(params):
    return quadrobust.Quadrotor(params)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def pytest_report_header(config):
    return f"quadrobust {quadrobust.__version__} from {os.path.dirname(quadrobust.__file__)}"
