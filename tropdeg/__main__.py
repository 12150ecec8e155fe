"""``python -m tropdeg`` runs the command-line interface."""

from tropdeg.cli import main

raise SystemExit(main())
