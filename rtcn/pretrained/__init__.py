"""Policies shipped inside the package, so a fresh install can imitate without training or the Hub.

`DEFAULT_POLICY` is a folder `load_tcn` and `rtcn eval --policy` read: a tcn checkpoint exported by
`recipes/make_default_policy.sh`, whose README.md (the model card) gives the command and its held-out numbers.
"""

from pathlib import Path

PRETRAINED_DIR = Path(__file__).parent  # exported policies shipped with the package, one folder each
DEFAULT_POLICY = PRETRAINED_DIR / "tcn_6arms"
