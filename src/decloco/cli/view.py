"""``decloco view RUN_DIR|PARAMS_FILE --body BODY``: MuJoCo's viewer running the controller live.

The episode is the one the engine measures (``simulation.live.LiveEpisode``), stepped one
control period at a time at real time (``--speed``), with the forward displacement on screen.
Keys: Space pauses and resumes, R restarts the unperturbed episode, P restarts with the next
micro-perturbed episode of the measure (episode 1, 2, ... of ``decloco evaluate --seed S
--perturb SIGMA``, so the distance at its end is that episode's). Each is also said on the
terminal. MuJoCo's own keys and mouse (rotate, zoom, F1 help, Tab and Shift+Tab for its panels,
visual toggles) work as usual.
"""

from __future__ import annotations

import os
import queue
import sys
import threading
import time

import click

from decloco.bodies import body_set, resolve_body
from decloco.cli.options import SECONDS, SEED, FloatRange, with_seconds
from decloco.errors import UserError
from decloco.limits import MAX_PERTURBATION
from decloco.reporting.runs import load_solution
from decloco.simulation.perturbation import DEFAULT_SIGMA

KEY_SPACE, KEY_P, KEY_R = 32, 80, 82  # GLFW key codes, as mujoco.viewer's key_callback receives them


def register(cli: click.Group) -> None:
    cli.add_command(view)


@click.command()
@click.argument("source", metavar="RUN_DIR|PARAMS_FILE")
@click.option("--body", default=None, help="The body to watch: a standard name or a body file "
                                          "(default: the first training body).")
@click.option("--seconds", type=SECONDS, help="Episode length (default: the run's).")
@click.option("--perturb", type=FloatRange(min=0.0, max=MAX_PERTURBATION, min_open=True), default=DEFAULT_SIGMA,
              show_default=True, metavar="SIGMA", help="The σ in rad of the micro-perturbed episodes key P starts.")
@click.option("--seed", type=SEED, default=0, show_default=True,
              help="Seed of the perturbed episodes' draws (as decloco evaluate --seed).")
@click.option("--speed", type=FloatRange(min=0.05, max=20.0), default=1.0, show_default=True,
              help="Simulated seconds per wall-clock second (1: real time).")
def view(source, body, seconds, perturb, seed, speed) -> None:
    """Watch a solution walk on BODY in MuJoCo's viewer, live (Space: pause, R: restart, P: perturbed)."""
    solution = load_solution(source)
    # the first training body: a run's bodies may be sets (train, generated:N:S, a folder)
    robot_body = resolve_body(body) if body else body_set(",".join(solution.training_bodies))[0]
    simulation = with_seconds(solution.simulation, seconds)
    check_display()
    import mujoco.viewer  # opens GLFW: only once a display is known to be there

    from decloco.bodies import build_model
    from decloco.simulation.live import LiveEpisode

    robot = build_model(robot_body, **simulation.model_options())
    live = LiveEpisode(robot, solution.controller, solution.params, simulation)
    session = ViewSession(live, sigma=perturb, seed=seed, speed=speed)
    click.echo(f"{solution.controller.name} on {robot_body.name}, {simulation.seconds:g} s episodes on "
               f"{simulation.physics}: Space pause, R restart, P next micro-perturbed episode (σ {perturb:g}), "
               "Tab / Shift+Tab MuJoCo's panels, close the window to quit")
    keys: queue.SimpleQueue[int] = queue.SimpleQueue()
    before = set(threading.enumerate())
    try:
        handle = mujoco.viewer.launch_passive(robot.model, live.data, key_callback=keys.put,
                                             show_left_ui=False, show_right_ui=False)
    except Exception as error:  # GLFW could not open a window on this display
        raise UserError(f"decloco view could not open MuJoCo's viewer ({type(error).__name__}: "
                        f"{str(error).strip() or 'no window'}); {RENDER_HINT}") from None
    window_threads = set(threading.enumerate()) - before  # the viewer's render thread (a daemon)
    try:
        session.run(handle, keys)
    finally:
        # Let the render thread leave its loop and free its window before the interpreter ends
        # GLFW at exit (on Ctrl-C or SIGTERM too): ending GLFW under a drawing window crashes.
        handle.close()
        for thread in window_threads:
            thread.join(timeout=10)


RENDER_HINT = "without a screen, decloco render RUN --body BODY -o gait.mp4 films the same episode"


def check_display() -> None:
    """A display to open a window on, or one line saying there is none."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise UserError(f"decloco view needs a display and none is set ($DISPLAY is empty); {RENDER_HINT}")


class ViewSession:
    """The viewer's loop: keys, one control period at a time at ``speed`` x real time, the text."""

    def __init__(self, live, *, sigma: float, seed: int, speed: float):
        self.live, self.sigma, self.seed, self.speed = live, sigma, seed, speed
        self.paused = False
        self.repeat: int | None = None  # the measure's episode on screen (None: unperturbed)
        self.next_repeat = 0

    def describe(self) -> str:
        return "unperturbed episode" if self.repeat is None else (
            f"micro-perturbed episode {self.repeat + 1} (σ {self.sigma:g}, seed {self.seed})")

    def press(self, key: int) -> None:
        live = self.live
        if key == KEY_SPACE:
            self.paused = not self.paused
            click.echo(f"{'paused' if self.paused else 'resumed'} at {live.time:.2f} s: "
                       f"dx {live.displacement_x:+.3f} m")
        elif key == KEY_R:
            self.repeat = None
            live.reset()
            click.echo(f"restarted: {self.describe()}")
        elif key == KEY_P:
            self.repeat, self.next_repeat = self.next_repeat, self.next_repeat + 1
            live.reset(live.perturbed(self.repeat, self.sigma, self.seed))
            click.echo(f"restarted: {self.describe()}")

    def text(self) -> tuple[str, str]:
        live = self.live
        state = "paused" if self.paused else ("ended" if live.done else "running")
        return ("dx\ntime\nepisode\n", f"{live.displacement_x:+.3f} m\n{live.time:.2f} s ({state})\n{self.describe()}\n"
                "Space pause   R restart   P perturbed")

    def run(self, handle, keys: queue.SimpleQueue) -> None:
        import mujoco

        live = self.live
        handle.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        handle.cam.trackbodyid = 1  # the core, the first body after the world
        handle.cam.distance, handle.cam.elevation = 1.2, -25.0
        wall, simulated = time.perf_counter(), live.time
        ended = False
        while handle.is_running():
            while not keys.empty():
                with handle.lock():
                    self.press(keys.get())
                wall, simulated = time.perf_counter(), live.time
                ended = False
            if not self.paused and not live.done:
                with handle.lock():
                    live.step()
            if live.done and not ended:
                ended = True
                click.echo(f"end of the {self.describe()}: dx {live.displacement_x:+.3f} m after {live.time:.2f} s"
                           + (" (diverged)" if live.diverged else ""))
            label, value = self.text()
            handle.set_texts((mujoco.mjtFontScale.mjFONTSCALE_150, mujoco.mjtGridPos.mjGRID_TOPLEFT, label, value))
            handle.sync()
            if self.paused or live.done:
                time.sleep(1 / 60)
                wall, simulated = time.perf_counter(), live.time
                continue
            ahead = (live.time - simulated) / self.speed - (time.perf_counter() - wall)
            if ahead > 0:
                time.sleep(ahead)
