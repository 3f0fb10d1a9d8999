"""``python -m flexfmu``: the ``flexfmu`` command line."""
import sys

from flexfmu._console import main

sys.exit(main())
