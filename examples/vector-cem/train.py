"""Run the example from a checkout: python examples/vector-cem/train.py [--out out/vector-cem] [--iterations 40]."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from quadctl_vector_cem import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
