import pytest
import torch

torch.set_num_threads(1)


@pytest.fixture(scope="session", autouse=True)
def _quiet_warp():
    import warp as wp

    wp.config.log_level = 30  # warnings and errors only: keeps JSON output on stdout clean
