import sys

from warpcat.cli import main

if __name__ == "__main__":  # not when a spawned worker process imports the main module (warpcat.model.parallel)
    sys.exit(main())
