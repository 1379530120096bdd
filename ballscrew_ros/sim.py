# SPDX-License-Identifier: Apache-2.0
"""`python -m ballscrew_ros.sim`: the offline simulator (same as `ballscrew-sim`)."""

import sys

from ballscrew_ros.cli.sim import main

if __name__ == "__main__":
    sys.exit(main())
