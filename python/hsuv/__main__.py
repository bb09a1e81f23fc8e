"""python -m hsuv: the same as the ``hsuv`` command (hsuv.cli)."""
import sys

from .cli import main

sys.exit(main())
