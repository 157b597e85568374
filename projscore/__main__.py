"""``python -m projscore`` = the ``projscore`` command."""

from .cli import main

main()
