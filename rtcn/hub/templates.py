"""The card templates in dataset_cards/, rendered strictly: a figure missing from the context is an error."""

from pathlib import Path
from typing import Any

import jinja2

CARDS_DIR = Path(__file__).resolve().parents[2] / "dataset_cards"


def render(template: str, **context: Any) -> str:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(CARDS_DIR), undefined=jinja2.StrictUndefined, keep_trailing_newline=True
    )
    return env.get_template(template).render(**context)
