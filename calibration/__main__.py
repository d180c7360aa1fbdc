"""`python -m calibration ...` is `jaxses calibrate ...`."""

import sys

from .cli import main

sys.exit(main(sys.argv[1:]))
