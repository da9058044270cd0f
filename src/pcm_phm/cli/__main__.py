"""``python -m pcm_phm.cli``: the same as the ``pcm-phm`` command."""

import sys

from pcm_phm.cli import main

if __name__ == "__main__":
    sys.exit(main())
