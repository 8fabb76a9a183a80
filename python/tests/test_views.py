"""The numpy views are the samples' memory, not copies."""

import ctypes

import numpy as np
import pytest

from fleet.views import SliceView
from fleet.wire import COMMAND_DTYPE, STATE_DTYPE, RobotCommand, RobotState


def test_a_state_view_is_the_memory_and_read_only():
    raw = (RobotState * 3)()
    raw[2].x, raw[2].task_done = 4.5, 1
    view = SliceView(STATE_DTYPE, 3, writeable=False).at(ctypes.addressof(raw))
    assert view.__array_interface__["data"][0] == ctypes.addressof(raw)
    assert view["x"][2] == 4.5 and view["task_done"][2] == 1
    raw[0].theta = -1.25  # written by the "sim" after the view was made: seen through it
    assert view["theta"][0] == -1.25
    with pytest.raises(ValueError):
        view["x"][0] = 1.0


def test_a_command_view_writes_the_sample():
    raw = (RobotCommand * 2)()
    view = SliceView(COMMAND_DTYPE, 2, writeable=True).at(ctypes.addressof(raw))
    view["v"] = [0.1, 0.2]
    view["phase"][1] = 1
    view["ref_x"] = np.nan
    assert (raw[0].v, raw[1].v, raw[1].phase) == (0.1, 0.2, 1)
    assert np.isnan(raw[1].ref_x)
