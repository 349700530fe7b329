"""Loss curves from a lerobot-train run, read back from the log lines it prints.

lerobot-train 0.6.1 logs only to stdout (and optionally wandb): every `log_freq` steps a line
`step:<n> smpl:... ep:... epch:... loss:0.123 grdn:... lr:... <policy sub-losses>`, and with
`--eval_steps` a line `step <n>: eval_loss=<x>`. The step count there is abbreviated above 999
(`1K`), so exact steps are recovered from the line's position and `log_freq` when needed.
"""

import re
from pathlib import Path

_TRAIN_LINE = re.compile(r"\bstep:(\S+) smpl:\S+ ep:\S+ epch:\S+ (.*)$")
_EVAL_LINE = re.compile(r"\bstep (\d+): eval_loss=([-+0-9.eE]+|nan|inf)")
_METRIC = re.compile(r"(\w+):([-+0-9.eE]+|nan|inf)\b")

Curves = dict[str, tuple[list[int], list[float]]]


def parse_train_log(text: str, log_freq: int) -> Curves:
    """`train/<name>` for every logged quantity whose name contains "loss", plus `eval/loss`."""
    curves: Curves = {}

    def add(name: str, step: int, value: float) -> None:
        steps, values = curves.setdefault(name, ([], []))
        steps.append(step)
        values.append(value)

    n_train_lines = 0
    for line in text.splitlines():
        if match := _TRAIN_LINE.search(line):
            n_train_lines += 1
            step_text = match.group(1)
            step = int(step_text) if step_text.isdigit() else n_train_lines * log_freq
            for name, value in _METRIC.findall(match.group(2)):
                if "loss" in name:
                    add(f"train/{name}", step, float(value))
        elif match := _EVAL_LINE.search(line):
            add("eval/loss", int(match.group(1)), float(match.group(2)))
    return curves


def read_train_log(path: Path, log_freq: int) -> Curves:
    return parse_train_log(path.read_text(errors="replace"), log_freq)
