"""``python -m tropdeg`` runs the command-line interface."""

from tropdeg.cli import run

run()
