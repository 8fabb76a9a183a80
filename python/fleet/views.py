"""Zero-copy numpy views of iceoryx2 samples in shared memory, and plain reads of headers."""

from __future__ import annotations

import ctypes

import numpy as np


class SliceView:
    """Makes numpy structured arrays of ``n`` elements of ``dtype`` at a sample's address,
    without copying: the array's memory is the sample's (its buffer type is built once)."""

    def __init__(self, dtype: np.dtype, n: int, writeable: bool):
        self.dtype = dtype
        self.n = n
        self.writeable = writeable
        self._buffer = ctypes.c_char * (dtype.itemsize * n)

    def at(self, address: int) -> np.ndarray:
        """The view of the ``n`` elements at ``address`` (read-only unless ``writeable``)."""
        array = np.frombuffer(self._buffer.from_address(address), self.dtype, self.n)
        if not self.writeable:
            array.flags.writeable = False
        return array


def header_at(struct, address: int):
    """A copy of the ctypes structure ``struct`` at ``address``."""
    return struct.from_buffer_copy(ctypes.string_at(address, ctypes.sizeof(struct)))


def slice_len(sample) -> int:
    """The number of elements in a slice sample's payload."""
    return sample.header.number_of_elements
