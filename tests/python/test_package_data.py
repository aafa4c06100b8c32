"""The sample flight log ships inside the package (it was in tests/data, which a wheel
does not contain), with its JSON sidecar and the README that gives origin and licence."""

from pathlib import Path

import numpy as np

import quadrobust
from quadrobust import flight_data as fd


def test_sample_log_is_package_data_and_loads():
    path = fd.sample_log_path()
    package = Path(quadrobust.__file__).resolve().parent
    # inside the package's source directory (the dev build links its modules to it)
    source = Path(fd.__file__).resolve().parent
    assert path.is_file() and path.parent == source / "data"
    assert path.name == fd.SAMPLE_LOG and "tests" not in path.relative_to(source).parts
    assert (path.with_suffix(".json")).is_file()
    readme = (path.parent / "README.md").read_text()
    assert "MIT" in readme and "PX4/flight-review-rs" in readme
    log = fd.load_px4_log(path)
    assert log.meta["short_name"] == "battery_brownout_v6c"
    assert log.gyro.shape[1] == 3 and np.all(np.diff(log.t_imu) > 0)
    assert package.name == "quadrobust"
