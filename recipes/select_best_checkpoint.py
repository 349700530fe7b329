"""Early stopping after training: the checkpoint of a lerobot-train run with the lowest held-out eef error.

    .venv/bin/python recipes/select_best_checkpoint.py --run-dir outputs/train/tcn [--episodes 9 19 29]

The same library call as `rtcn best-checkpoint`; prints every checkpoint's score and writes
<run_dir>/best_checkpoint.json.
"""

import argparse
from pathlib import Path

from rtcn.policies.tcn.cli import run_best_checkpoint


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run-dir", type=Path, required=True, help="the lerobot-train --output_dir")
    parser.add_argument("--episodes", type=int, nargs="+", default=None, help="score on these episodes instead")
    run_best_checkpoint(parser.parse_args())


if __name__ == "__main__":
    main()
