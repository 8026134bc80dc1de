"""``python -m geodesy.cli``."""

from geodesy.cli.main import main

raise SystemExit(main())
