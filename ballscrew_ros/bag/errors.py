# SPDX-License-Identifier: Apache-2.0
"""The one exception type of the bag package."""


class BagError(Exception):
    """A bag could not be written, read or repaired; the message names the file and the cause."""
