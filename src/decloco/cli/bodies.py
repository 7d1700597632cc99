"""``decloco bodies list | show BODY | export BODY -o FILE.xml | generate --count N --out DIR``."""

from __future__ import annotations

from pathlib import Path

import click
from rich.console import Console
from rich.markup import escape
from rich.table import Table
from rich.tree import Tree

from decloco.atomic import atomic_write_text, output_target
from decloco.bodies import build_model, export_xml, resolve_body, role, standard_body, standard_names
from decloco.bodies.generator import body_depth, generate_bodies, write_body_files
from decloco.bodies.tree import Module


def register(cli: click.Group) -> None:
    cli.add_command(bodies)


@click.group()
def bodies() -> None:
    """The 22 Revolve2 v1 standard bodies and your own body files."""


@bodies.command("list")
def list_bodies() -> None:
    """Every standard body: hinges, bricks, mass and its role in the paper (train/test)."""
    table = Table(title="Revolve2 v1 standard bodies")
    for column, justify in (("body", "left"), ("hinges", "right"), ("bricks", "right"), ("mass (kg)", "right"), ("role", "left")):
        table.add_column(column, justify=justify)
    for name in standard_names():
        body = standard_body(name)
        table.add_row(name, str(body.num_hinges), str(body.num_bricks), f"{body.mass:.3f}", role(name))
    Console().print(table)


@bodies.command()
@click.argument("body")
def show(body: str) -> None:
    """The module tree of BODY (a standard name or a .json/.toml body file), its counts and mass."""
    resolved = resolve_body(body)
    order = {path: index for index, path in enumerate(resolved.hinge_paths)}
    tree = Tree(f"[bold]{resolved.name}[/bold]: core")

    def add(branch: Tree, module: Module, path: tuple[str, ...]) -> None:
        for face, child in module.children.items():
            child_path = path + (face,)
            label = f"{face}: {child.type}"
            if child.rotation_deg:
                label += f" (rotated {child.rotation_deg:g}°)"
            if child.type == "hinge":
                label += escape(f"  [hinge {order[child_path]}]")
            add(branch.add(label), child, child_path)

    add(tree, resolved.root, ())
    console = Console()
    console.print(tree)
    model = build_model(resolved).model
    click.echo(
        f"hinges {resolved.num_hinges}, bricks {resolved.num_bricks}, mass {resolved.mass:.3f} kg, "
        f"rests with the core at z = {model.qpos0[2]:.4f} m, role: {role(resolved.name)}"
    )


@bodies.command()
@click.argument("body")
@click.option("-o", "--output", "output", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="MJCF file to write.")
@click.option("--no-torque-limit", is_flag=True, help="Lift the servo torque limit (the paper's MuJoCo 2.x ignored it).")
def export(body: str, output: Path, no_torque_limit: bool) -> None:
    """Write BODY as MJCF that plain MuJoCo loads."""
    resolved = resolve_body(body)
    output_target(output)  # refused before the model is built, not after
    atomic_write_text(output, export_xml(resolved, torque_limited=not no_torque_limit))
    click.echo(f"wrote {output} ({resolved.name}: {resolved.num_hinges} hinges, {resolved.num_bricks} bricks)")


@bodies.command()
@click.option("--count", required=True, type=int, help="How many bodies.")
@click.option("--seed", default=0, show_default=True, type=int,
              help="Body i of seed S is always the same, whatever the count.")
@click.option("--out", "out", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="Folder for the body files DIR/gen-S-NNNN.json (new, empty, or this generation's).")
@click.option("--min-hinges", default=4, show_default=True, type=int, help="Fewest hinges.")
@click.option("--max-hinges", default=12, show_default=True, type=int, help="Most hinges.")
@click.option("--min-modules", default=None, type=int,
              help="Fewest modules, the core included.  [default: 12, or --max-modules if smaller]")
@click.option("--max-modules", default=20, show_default=True, type=int, help="Most modules, the core included.")
def generate(count: int, seed: int, out: Path, min_hinges: int, max_hinges: int, min_modules: int | None,
             max_modules: int) -> None:
    """Write random bodies shaped like the standard ones as body files, and list them."""
    generated = generate_bodies(count, seed, min_hinges=min_hinges, max_hinges=max_hinges,
                                min_modules=min_modules, max_modules=max_modules)
    write_body_files(generated, out)
    table = Table(title=f"{count} generated bodies, seed {seed}")
    for column, justify in (("body", "left"), ("hinges", "right"), ("bricks", "right"), ("depth", "right"),
                            ("mass (kg)", "right")):
        table.add_column(column, justify=justify)
    for body in generated:
        table.add_row(body.name, str(body.num_hinges), str(body.num_bricks), str(body_depth(body)), f"{body.mass:.3f}")
    Console().print(table)
    click.echo(f"wrote {count} body files to {out}")
