"""python -m agents run ... | python -m agents fleet ... (see agents.cli)."""

import sys

from agents.cli import main

if __name__ == "__main__":
    sys.exit(main())
