import sys

from warpcat.cli import main

if __name__ == "__main__":  # not when imported (multiprocessing's spawn imports the main module)
    sys.exit(main())
