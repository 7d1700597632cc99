"""``decloco report STUDY.toml``: docs/results.md, its figures and the shipped models, from the runs."""

from __future__ import annotations

from pathlib import Path

import click

from decloco.cli.options import every_core_if_zero, threads_option
from decloco.atomic import output_target
from decloco.errors import UserError
from decloco.reporting.claims import generalist_check, goal_check
from decloco.reporting.episode_cache import EpisodeCache
from decloco.reporting.study import load_study, ship_models, shipped_files, write_results


def register(cli: click.Group) -> None:
    cli.add_command(report)


@click.command()
@click.argument("manifest", type=click.Path(dir_okay=False, path_type=Path), metavar="STUDY.toml")
@click.option("--out", "output", type=click.Path(dir_okay=False, path_type=Path), default=Path("docs/results.md"),
              show_default=True, help="Markdown to write; its PNG figures go to results/ beside it.")
@click.option("--models", "models", type=click.Path(file_okay=False, path_type=Path), default=Path("models"),
              show_default=True, help="Folder for each shipped group's NAME.json and NAME.generations.csv.")
@click.option("--cache", "cache", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Folder of episodes already simulated, read and added to  [default: cache/ beside STUDY.toml]")
@click.option("--no-cache", is_flag=True, help="Simulate every episode again and leave the cache alone.")
@threads_option()
def report(manifest, output, models, cache, no_cache, threads) -> None:
    """Re-run every run of a study on all bodies and write the results document, figures and models.

    STUDY.toml lists groups of run directories (see docs/results.md's first lines and
    studies/study.toml); the document is written from the runs alone, so it regenerates exactly.
    Episodes are kept in a cache folder, so a report after adding a group simulates only that group.
    """
    if no_cache and cache is not None:
        raise UserError("--cache and --no-cache: choose one")
    if output.suffix.lower() != ".md":
        raise UserError(f"--out {output}: the results document must be a .md file")
    output_target(output)
    for folder, what in ((models, "--models"), (output.parent / "results", "the figures' folder")):
        if folder.exists() and not folder.is_dir():
            raise UserError(f"{what} {folder}: exists and is not a folder")
    cache = None if no_cache else EpisodeCache(cache if cache is not None else manifest.parent / "cache")
    if cache is not None and cache.folder.exists() and not cache.folder.is_dir():
        raise UserError(f"--cache {cache.folder}: exists and is not a folder")
    study = load_study(manifest, threads=every_core_if_zero(threads), cache=cache)
    for name, _ in shipped_files(study):  # every target checked before the first is written
        output_target(models / f"{name}.json")
        output_target(models / f"{name}.generations.csv")
    written = write_results(study, output, manifest_name=manifest.as_posix())
    written += ship_models(study, models)
    for path in written:
        click.echo(f"wrote {path}")
    if cache is not None:
        click.echo(f"episodes: {cache.hits} body evaluations read from {cache.folder} ({cache.checked} files "
                   f"checked by re-simulating one episode, {cache.stale} stale), {cache.misses} simulated")
    check = goal_check(study.group(study.goal))
    click.echo(f"goal ({study.goal}): {'met' if check.met else 'not met'}")
    generalist = generalist_check(study)
    if generalist is not None:
        click.echo(f"generalist goal ({generalist.group}): {'met' if generalist.met else 'not met'}")
