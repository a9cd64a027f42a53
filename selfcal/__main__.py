"""``python -m selfcal`` is the ``selfcal`` console script."""

from selfcal._cli import main

raise SystemExit(main())
