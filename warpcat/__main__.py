import sys

from warpcat.cli import main

sys.exit(main())
