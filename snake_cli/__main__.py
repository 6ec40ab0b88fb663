"""``python -m snake_cli ...``: the command line without its installed script (``snake-cosim``)."""
import sys

from snake_cli.main import main

sys.exit(main())
