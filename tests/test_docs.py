"""Keep the docs true by mechanism: README's rtcn flags exist in the parsers they name, and every results
table sits in a section that the script which measured it wrote, with its command line."""

import argparse
import dataclasses
import json
import re
import shlex
from pathlib import Path

import pytest

from rtcn.cli.main import build_parser
from rtcn.eval.cross_robot import CrossRobotEvalConfig
from rtcn.eval.metrics_schema import CAUSAL, MEAN_POSITION, SUPERVISED, UNSMOOTHED
from rtcn.policies.tcn.configuration_tcn import TCNConfig
from rtcn.pretrained import DEFAULT_POLICY

REPO = Path(__file__).resolve().parent.parent
README = REPO / "README.md"
EVAL_DOC = REPO / "docs" / "eval.md"
LEARNING_DOC = REPO / "docs" / "learning.md"
RESULTS_DOCS = [REPO / "docs" / "RESULTS.md", LEARNING_DOC]
FLAG = re.compile(r"^--[A-Za-z][\w.-]*")


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    """Each `rtcn COMMAND`'s parser; also "" for `rtcn` itself and "COMMAND" for README's `rtcn COMMAND
    --help` (a placeholder: its flags must hold for every command)."""
    parser = build_parser()
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    commands = dict(action.choices)
    common = argparse.ArgumentParser(add_help=False)
    shared = set.intersection(*(set(p._option_string_actions) for p in commands.values()))
    for flag in shared:
        common.add_argument(flag, action="store_true")
    return commands | {"": parser, "COMMAND": common}


def rtcn_lines(markdown: str) -> list[str]:
    """Every `rtcn COMMAND ...` line README shows: fenced code lines (continuations joined, comments cut)
    and inline code spans."""
    lines = []
    for block in re.findall(r"^```[^\n]*\n(.*?)^```", markdown, re.S | re.M):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split(" #", 1)[0].strip()
            if line.startswith("rtcn "):
                lines.append(line)
    lines += [span for span in re.findall(r"`([^`\n]+)`", markdown) if span.startswith("rtcn ")]
    return lines


def flags_of(line: str) -> tuple[str, list[str], list[str]]:
    """(command, its own --flags, the lerobot-train flags after a bare `--`) of one `rtcn` line."""
    words = shlex.split(line.replace("[", " ").replace("]", " ").replace("|", " "))
    command, rest = (words[1], words[2:]) if len(words) > 1 and not words[1].startswith("-") else ("", words[1:])
    extra = rest[rest.index("--") + 1 :] if "--" in rest else []
    own = rest[: rest.index("--")] if "--" in rest else rest
    found = [FLAG.match(w).group(0) for w in own if FLAG.match(w)]
    return command, found, [FLAG.match(w).group(0) for w in extra if FLAG.match(w)]


def test_flags_of_reads_optional_and_passthrough_flags():
    """The extractor itself, on a line shaped like README's (so an empty result cannot pass silently)."""
    line = "rtcn train --root DIR --out OUT [--loss triplet|npairs] -- --policy.margin=5 --eval_steps=2"
    assert flags_of(line) == ("train", ["--root", "--out", "--loss"], ["--policy.margin", "--eval_steps"])
    assert flags_of("rtcn --version") == ("", ["--version"], [])


def test_every_readme_rtcn_flag_exists_in_its_parser():
    commands = _subcommands()
    lines = rtcn_lines(README.read_text())
    assert len(lines) >= 5, lines  # README shows collect, replay, eval, card, push... lines
    missing = []
    for line in lines:
        command, own, _ = flags_of(line)
        if command not in commands:
            missing.append(f"`{line}`: no command `rtcn {command}`")
            continue
        known = commands[command]._option_string_actions
        missing += [f"`{line}`: `rtcn {command}` has no {flag}" for flag in own if flag not in known]
    assert not missing, "\n".join(missing)


# Flags lerobot's own parser reads before the policy config (the choice of class, a saved policy, plugins).
LEROBOT_POLICY_FLAGS = {"type", "path", "discover_packages_path"}


def test_every_flag_states_at_most_one_default():
    """A flag's --help gives one default: argparse's "(default: X)" or the help's own "unset: ...", not both
    (nor two "unset:" clauses, as `rtcn card --repo-id` had)."""
    commands = {name: p for name, p in _subcommands().items() if name not in ("", "COMMAND")}
    for name, parser in commands.items():
        formatter = parser._get_formatter()
        for action in parser._actions:
            text = " ".join((formatter._get_help_string(action) or "").split())
            stated = text.count("(default:") + text.count("unset:")
            assert stated <= 1, f"rtcn {name} {'/'.join(action.option_strings)}: {text}"
    card_repo_id = next(a for a in commands["card"]._actions if "--repo-id" in a.option_strings)
    assert "unset: USER/<root folder name>" in card_repo_id.help


def test_readme_opening_says_what_the_shipped_policy_is():
    """The opening paragraph names the model by what the shipped config trains: its reader (the regression
    head or the keypoint reader), with the time-contrastive term's weight as config.json records it."""
    opening = README.read_text().split("\n## ", 1)[0]
    config = json.loads((DEFAULT_POLICY / "config.json").read_text())
    words = " ".join(opening.split())
    assert "image-to-position regressor" in words
    assert f"its time-contrastive term has weight {config['tcn_weight']:g}" in words
    if config.get("reader") == "keypoint":
        assert "The shipped policy is the keypoint reader (`--policy.reader=keypoint`" in words
    elif config["tcn_weight"] == 0:
        assert "The shipped policy is the regressor alone" in words


def test_every_readme_policy_flag_is_a_tcn_config_field():
    fields = {f.name for f in dataclasses.fields(TCNConfig)} | LEROBOT_POLICY_FLAGS
    named = set(re.findall(r"--policy\.(\w+)", README.read_text()))
    assert named, "README names no --policy.X flag: the check would pass on nothing"
    assert not named - fields, f"README names --policy flags TCNConfig lacks: {sorted(named - fields)}"


def test_eval_doc_describes_every_eval_flag_and_baseline():
    """docs/eval.md's flag table has a row for every `rtcn eval` flag (it lacked `--smoothing-hz`), the
    smoothing row states the config's default, and the list of what the eval measures names every baseline
    metrics.json holds (it named two of three) and the fused head (it said per-camera predictions averaged)."""
    text = EVAL_DOC.read_text()
    rows = {m[0]: m[1] for m in re.findall(r"^\| (`--[^|]+) \| ([^\n]+) \|$", text, re.M)}
    documented = {flag for cell in rows for flag in re.findall(r"`(--[\w-]+)`", cell)}
    parser = _subcommands()["eval"]
    flags = {s for a in parser._actions for s in a.option_strings if s.startswith("--") and s != "--help"}
    assert flags - documented == set(), f"rtcn eval flags without a row in docs/eval.md: {sorted(flags - documented)}"
    assert documented - flags == set(), f"docs/eval.md rows for flags rtcn eval lacks: {sorted(documented - flags)}"
    assert f"(default {CrossRobotEvalConfig.smoothing_hz:g};" in rows["`--smoothing-hz`"]
    measures = " ".join(text.split("\n4. scores the embeddings", 1)[0].split())
    assert "four **baselines**" in measures
    for name in (MEAN_POSITION, UNSMOOTHED, SUPERVISED, CAUSAL):
        assert f"- `{name}`:" in measures, name
    assert "predictions averaged" not in measures
    assert "`--policy.fusion=concat` a single regression head reads every camera's embedding" in measures


def sections(markdown: str) -> list[tuple[str, int, int]]:
    """(name, first line, last line) of each `<!-- BEGIN name -->` ... `<!-- END name -->` section."""
    found, open_at = [], None
    for number, line in enumerate(markdown.splitlines()):
        begin = re.fullmatch(r"<!-- BEGIN (.+) -->", line.strip())
        end = re.fullmatch(r"<!-- END (.+) -->", line.strip())
        if begin:
            assert open_at is None, f"line {number + 1}: BEGIN {begin[1]} inside {open_at[0]}"
            open_at = (begin[1], number)
        elif end:
            assert open_at is not None and open_at[0] == end[1], f"line {number + 1}: unmatched END {end[1]}"
            found.append((open_at[0], open_at[1], number))
            open_at = None
    assert open_at is None, f"BEGIN {open_at[0]} is never closed"
    return found


def unowned_tables(markdown: str) -> list[str]:
    """Table rows outside every marked section, and marked sections with a table but no `Command:` line."""
    lines = markdown.splitlines()
    marked = sections(markdown)
    problems = []
    for number, line in enumerate(lines):
        if line.lstrip().startswith("|") and not any(lo < number < hi for _, lo, hi in marked):
            problems.append(f"line {number + 1}: table row outside a generated section: {line[:60]}")
    for name, lo, hi in marked:
        body = lines[lo + 1 : hi]
        has_table = any(line.lstrip().startswith("|") for line in body)
        if has_table and not any(line.startswith("Command: `") for line in body):
            problems.append(f"section {name} (line {lo + 1}) has a table but no `Command:` line")
    return problems


def test_unowned_tables_detects_hand_written_rows():
    text = "# R\n\n| a |\n|---|\n\n<!-- BEGIN x -->\n| b |\n<!-- END x -->\n"
    assert [p.split(":")[0] for p in unowned_tables(text)] == [
        "line 3",
        "line 4",
        "section x (line 6) has a table but no `Command",
    ]
    ok = "<!-- BEGIN x -->\nCommand: `python b.py`\n\n| b |\n|---|\n<!-- END x -->\n"
    assert unowned_tables(ok) == []
    with pytest.raises(AssertionError, match="never closed"):
        sections("<!-- BEGIN x -->\n| b |\n")


# A measured quantity in prose: a number with a unit of length, time or ratio (`1.5x`, `45 minutes`, `2 cm`).
MEASURED = re.compile(r"(?<![\w.])(\d+(?:\.\d+)?)(?:-| )?(cm|min|minutes?|s|x|%)(?!\w)")
# Appeals to run-to-run variance that no table with several seeds backs.
SEED_APPEAL = re.compile(r"seeds? (?:can )?separates?|seed (?:noise|variance)|within (?:the )?noise", re.I)


def prose_outside_sections(markdown: str) -> list[tuple[int, str]]:
    """(line number, text) of every line outside the marked sections, with code spans and link targets cut."""
    lines, marked = markdown.splitlines(), sections(markdown)
    prose = []
    for number, line in enumerate(lines):
        if any(lo <= number <= hi for _, lo, hi in marked):
            continue
        prose.append((number + 1, re.sub(r"\]\([^)]*\)", "]", re.sub(r"`[^`]*`", "", line))))
    return prose


def unsourced_numbers(markdown: str) -> list[str]:
    """Measured quantities the prose states that no marked section states too; a clause that names a goal
    states a target, not a measurement, and may carry its number."""
    section_text = "\n".join("\n".join(markdown.splitlines()[lo : hi + 1]) for _, lo, hi in sections(markdown))
    written = {(float(n), unit.rstrip("s") or "s") for n, unit in MEASURED.findall(section_text)}
    problems = []
    text = "\n".join(f"\0{number}\0{line}" for number, line in prose_outside_sections(markdown))
    for clause in re.split(r"[.;:](?:\s|$)", text):
        if "goal" in clause:
            continue
        for match in MEASURED.finditer(clause):
            if (float(match[1]), match[2].rstrip("s") or "s") not in written:
                line = re.findall(r"\0(\d+)\0", text[: text.index(clause) + match.end()])[-1]
                problems.append(f"line {line}: {match[0]!r} is in no script-written section")
    return problems


def test_unsourced_numbers_tells_measurements_from_goals_and_sourced_ones():
    text = (
        "<!-- BEGIN x -->\nCommand: `python a.py`\n\n| 3.1 cm | 37.9 min |\n<!-- END x -->\n\n"
        "It reads 3.1 cm (`--steps 4800 --frames 60`). The run took about 45 minutes.\n"
        "The goal of 1.5x the floor is missed; imitation is 2.4x the floor.\n"
    )
    assert unsourced_numbers(text) == [
        "line 7: '45 minutes' is in no script-written section",
        "line 8: '2.4x' is in no script-written section",
    ]


def test_learning_prose_carries_no_number_of_its_own():
    """docs/learning.md's prose interprets its script-written sections: every measured quantity it states is
    one a section states (goals excepted), and it appeals to no seed variance, since no table has several seeds."""
    text = LEARNING_DOC.read_text()
    assert not unsourced_numbers(text), "\n".join(unsourced_numbers(text))
    appeals = [f"line {n}: {line.strip()}" for n, line in prose_outside_sections(text) if SEED_APPEAL.search(line)]
    assert not appeals, "\n".join(appeals)


@pytest.mark.parametrize("doc", RESULTS_DOCS, ids=lambda p: p.name)
def test_every_results_table_is_written_by_its_command(doc):
    assert not unowned_tables(doc.read_text()), "\n".join(unowned_tables(doc.read_text()))


def test_results_writer_replaces_its_own_marked_section(tmp_path, monkeypatch):
    """benchmarks/results.py writes inside markers, replaces only its section, and upgrades an unmarked one."""
    monkeypatch.syspath_prepend(str(REPO / "benchmarks"))
    from results import markers, write_section

    path = tmp_path / "RESULTS.md"
    path.write_text("# Results\n\n## Old\n\nCommand: `x`\n\n| a |\n|---|\n| 1 |\n\n## Other\n\nkept\n")
    write_section("Old", "| a |\n|---|\n| 2 |", command="python b.py", path=path)
    write_section("New", "| c |\n|---|\n| 3 |", command="python c.py", path=path)
    write_section("Old", "| a |\n|---|\n| 4 |", command="python b.py --again", path=path)
    text = path.read_text()
    assert unowned_tables(text) == []
    assert "| 4 |" in text and "| 1 |" not in text and "| 2 |" not in text and "kept" in text
    assert text.count(markers("Old")[0]) == 1 and text.count("## Old") == 1
    assert "Command: `python b.py --again`" in text and "Command: `python c.py`" in text
