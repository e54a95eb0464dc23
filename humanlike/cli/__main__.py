"""``python -m humanlike.cli``: the same as the ``humanlike`` command."""

from humanlike.cli import main

main()
