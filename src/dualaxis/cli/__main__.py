"""``python -m dualaxis.cli``: the same as the ``dualaxis`` console script."""

from . import main

main()
