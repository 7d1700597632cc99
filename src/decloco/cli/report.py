"""``decloco report STUDY.toml``: docs/results.md, its figures and the shipped models, from the runs."""

from __future__ import annotations

from pathlib import Path

import click

from decloco.cli.options import every_core_if_zero, threads_option
from decloco.atomic import output_target
from decloco.errors import UserError
from decloco.reporting.claims import goal_check
from decloco.reporting.study import load_study, ship_models, write_results


def register(cli: click.Group) -> None:
    cli.add_command(report)


@click.command()
@click.argument("manifest", type=click.Path(dir_okay=False, path_type=Path), metavar="STUDY.toml")
@click.option("--out", "output", type=click.Path(dir_okay=False, path_type=Path), default=Path("docs/results.md"),
              show_default=True, help="Markdown to write; its PNG figures go to results/ beside it.")
@click.option("--models", "models", type=click.Path(file_okay=False, path_type=Path), default=Path("models"),
              show_default=True, help="Folder for each shipped group's NAME.json and NAME.generations.csv.")
@threads_option()
def report(manifest, output, models, threads) -> None:
    """Re-run every run of a study on all bodies and write the results document, figures and models.

    STUDY.toml lists groups of run directories (see docs/results.md's first lines and
    studies/study.toml); the document is written from the runs alone, so it regenerates exactly.
    """
    if output.suffix.lower() != ".md":
        raise UserError(f"--out {output}: the results document must be a .md file")
    output_target(output)
    for folder, what in ((models, "--models"), (output.parent / "results", "the figures' folder")):
        if folder.exists() and not folder.is_dir():
            raise UserError(f"{what} {folder}: exists and is not a folder")
    study = load_study(manifest, threads=every_core_if_zero(threads))
    for group in study.role("shipped"):  # every target checked before the first is written
        output_target(models / f"{group.name}.json")
        output_target(models / f"{group.name}.generations.csv")
    written = write_results(study, output, manifest_name=manifest.as_posix())
    written += ship_models(study, models)
    for path in written:
        click.echo(f"wrote {path}")
    check = goal_check(study.group(study.goal))
    click.echo(f"goal ({study.goal}): {'met' if check.met else 'not met'}")
