"""``python -m robofdc``: the command line."""

from robofdc.cli import main

raise SystemExit(main())
