"""``python -m dualaxis``: the same as the ``dualaxis`` console script."""

from .cli import main

main()
