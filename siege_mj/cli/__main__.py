"""``python -m siege_mj.cli``, which the OSMesa fallback of siege_mj/reporting/video.py runs."""

import sys

from siege_mj.cli import main

sys.exit(main())
