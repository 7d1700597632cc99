"""The manual: mkdocs.yml and docs/ build without a single warning (no page missing from the nav,
no broken link or anchor), docs/cli.md names exactly the options each command defines, and
README.md stays a front page whose links into docs/ resolve.

docs/cli.md has one section per command, headed by the command in backticks (``## `decloco
train` ``, ``### `decloco bodies generate` ``); a section runs to the next heading. An option
named inside a code span or a synopsis line that starts with another command (`decloco
evaluate --repeats K`, `bench --episodes`) is checked against that command instead.
"""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
import unicodedata
from pathlib import Path

import click

from decloco.cli import cli

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
CLI_PAGE = ROOT / "docs" / "cli.md"
README_MAX_LINES = 150
CLICKS_OWN = {"--help", "--version"}  # every command answers --help; the group --version
OPTION = re.compile(r"(?<![\w-])--[A-Za-z][\w-]*")
HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")


# --- the build ------------------------------------------------------------------------------

def test_the_manual_builds_strictly_without_a_warning(tmp_path):
    missing = [name for name in ("mkdocs", "material") if importlib.util.find_spec(name) is None]
    assert not missing, f"{', '.join(missing)} not installed: `make setup` installs the docs extra"
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}  # Material's banner about MkDocs 2, not about the manual
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--config-file",
                           str(ROOT / "mkdocs.yml"), "--site-dir", str(tmp_path / "site")],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    output = done.stdout + done.stderr
    assert done.returncode == 0, output
    problems = [line for line in output.splitlines() if re.match(r"\s*(WARNING|ERROR)\b", line)]
    assert not problems, "\n".join(problems)
    built = {path.relative_to(tmp_path / "site").as_posix() for path in (tmp_path / "site").rglob("index.html")}
    assert "index.html" in built and "cli/index.html" in built


# --- docs/cli.md against the commands -------------------------------------------------------

def commands(group: click.Group = cli, path: tuple[str, ...] = ("decloco",)):
    """(path, command) for every command and group below ``group``, groups before their commands."""
    for name, command in sorted(group.commands.items()):
        yield (*path, name), command
        if isinstance(command, click.Group):
            yield from commands(command, (*path, name))


COMMANDS = dict(commands())


def defined_options(command: click.Command) -> set[str]:
    """Every option click defines on ``command``: its long names, or its short one where it has none."""
    names = set()
    for param in command.params:
        if isinstance(param, click.Option):
            flags = param.opts + param.secondary_opts
            names.update([flag for flag in flags if flag.startswith("--")] or flags)
    return names


def command_named(words: list[str]) -> tuple[str, ...] | None:
    """The command ``words`` start with (``decloco`` optional), or None when they name none."""
    words = words[1:] if words[:1] == ["decloco"] else words
    group, path = cli, ("decloco",)
    while isinstance(group, click.Group) and words and words[0] in group.commands:
        group, path, words = group.commands[words[0]], (*path, words[0]), words[1:]
    return path if len(path) > 1 else None


def cli_page_options() -> tuple[dict[tuple[str, ...], set[str]], dict[tuple[str, ...] | None, set[str]]]:
    """docs/cli.md read as the test reads it: the options each command's section names for that
    command (one section per command), and every option the page names, by the command it is named
    for (None: outside any command's section, and not for another command)."""
    sections: dict[tuple[str, ...], set[str]] = {}
    named: dict[tuple[str, ...] | None, set[str]] = {}
    section, fenced, line_command, prose = None, False, None, []

    def attribute(text: str, command):
        named.setdefault(command, set()).update(OPTION.findall(text))
        if command is not None and command == section:
            sections[section].update(OPTION.findall(text))

    def flush_prose():
        text = "\n".join(prose)
        for span in re.findall(r"`([^`]+)`", text):
            attribute(span, command_named(span.split()) or section)
        attribute(re.sub(r"`[^`]+`", " ", text), section)
        prose.clear()

    for line in CLI_PAGE.read_text().splitlines():
        if line.lstrip().startswith("```"):
            flush_prose()
            fenced, line_command = not fenced, None
            continue
        if fenced:  # a synopsis: a line naming a command, and its indented continuation lines
            if line.startswith("decloco "):
                line_command = command_named(line.split()) or section
            elif not line.startswith((" ", "\t")):
                line_command = section
            attribute(line, line_command or section)
            continue
        heading = HEADING.match(line)
        if heading:
            flush_prose()
            title = heading.group(2).replace("`", "").split()
            section = command_named(title) if title[:1] == ["decloco"] else None
            if title[:1] == ["decloco"]:
                assert section is not None and len(section) == len(title), f"docs/cli.md: no command {line!r}"
                assert section not in sections, f"docs/cli.md has two sections for {' '.join(section)}"
                sections[section] = set()
            continue
        prose.append(line)
    flush_prose()
    return sections, named


def test_every_command_has_a_section_naming_every_option_it_defines():
    sections, _ = cli_page_options()
    for path, command in COMMANDS.items():
        assert path in sections, f"docs/cli.md has no section `{' '.join(path)}`"
        missing = defined_options(command) - sections[path]
        assert not missing, f"docs/cli.md, `{' '.join(path)}`: {sorted(missing)} not documented"


def test_every_option_the_cli_page_names_exists_on_its_command():
    _, named = cli_page_options()
    everywhere = set().union(*map(defined_options, COMMANDS.values())) | CLICKS_OWN
    for path, options in named.items():
        known = everywhere if path is None else defined_options(COMMANDS[path]) | CLICKS_OWN
        unknown = options - known
        where = "outside any command's section" if path is None else f"for `{' '.join(path)}`"
        assert not unknown, f"docs/cli.md names {sorted(unknown)} {where}, which defines no such option"


# --- README.md: a front page ----------------------------------------------------------------

def slug(title: str) -> str:
    """A heading's anchor as MkDocs' toc extension makes it (Python-Markdown's slugify)."""
    text = unicodedata.normalize("NFKD", title.replace("`", "")).encode("ascii", "ignore").decode("ascii")
    return re.sub(r"[-\s]+", "-", re.sub(r"[^\w\s-]", "", text).strip().lower())


def anchors(page: Path) -> set[str]:
    fenced, found = False, set()
    for line in page.read_text().splitlines():
        if line.lstrip().startswith("```"):
            fenced = not fenced
        elif not fenced and (heading := HEADING.match(line)):
            found.add(slug(heading.group(2)))
    return found


def test_the_readme_is_a_front_page_whose_links_into_the_manual_resolve():
    text = README.read_text()
    assert len(text.splitlines()) <= README_MAX_LINES, \
        f"README.md has {len(text.splitlines())} lines: the reference belongs in docs/, the README links to it"
    links = [link for link in re.findall(r"\]\(([^)\s]+)\)", text) if not re.match(r"[a-z]+:", link)]
    assert any(link.startswith("docs/") for link in links) and "docs/index.md" in links
    for link in links:
        target, _, anchor = link.partition("#")
        path = ROOT / target
        assert path.is_file(), f"README.md links to {link}, which does not exist"
        assert path.resolve().is_relative_to(ROOT), f"README.md links outside the repository: {link}"
        if anchor:
            assert path.suffix == ".md" and anchor in anchors(path), f"README.md links to {link}: no such heading"
