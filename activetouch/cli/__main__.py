"""``python -m activetouch.cli``."""

import sys

from activetouch.cli import main

sys.exit(main())
