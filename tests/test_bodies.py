"""Bodies: the 22 standard bodies, their MuJoCo models against Revolve2 1.2.4's, body files."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from decloco.bodies import (
    TEST_BODIES, TRAIN_BODIES, build_model, export_xml, load_body_file, resolve_body, standard_body, standard_names,
)
from decloco.bodies import geometry
from decloco.bodies.standard import reference_counts
from decloco.controllers import make_controller
from decloco.simulation import Engine, SimulationConfig

from conftest import needs_training

NAMES = standard_names()


def test_there_are_22_standard_bodies_with_the_papers_sets():
    assert len(NAMES) == 22
    assert set(TRAIN_BODIES) == {"babya", "insect", "spider", "ant"}
    assert set(TEST_BODIES) == {"babyb", "gecko"}
    assert set(TRAIN_BODIES) | set(TEST_BODIES) <= set(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_standard_body_counts_equal_the_reference_file(name):
    body = standard_body(name)
    model = build_model(body).model
    hinges, bricks = reference_counts(name)
    assert (body.num_hinges, body.num_bricks) == (hinges, bricks)
    assert model.njnt == hinges + 1 and model.nu == hinges


@pytest.mark.parametrize("name", NAMES)
def test_hinge_anchors_and_axes_agree_with_revolve2(name, revolve2_reference):
    """Revolve2 turns every robot 180° about z (xyzw passed as wxyz): undo that, then compare."""
    reference = revolve2_reference[name]
    model = build_model(standard_body(name)).model
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    turn = np.diag([-1.0, -1.0, 1.0])
    assert [tuple(h["path"]) for h in reference["hinges"]] == list(standard_body(name).hinge_paths)
    for index, hinge in enumerate(reference["hinges"]):
        joint = index + 1  # joint 0 is the core's free joint
        # Revolve2 writes its model with 6 significant digits: 1e-6 m of slack per metre.
        np.testing.assert_allclose(data.xanchor[joint], turn @ np.array(hinge["anchor"]), atol=5e-6)
        axis = turn @ np.array(hinge["axis"])
        assert abs(abs(data.xaxis[joint] @ axis) - 1.0) < 1e-9
        assert model.body_mass[model.jnt_bodyid[joint]] == pytest.approx(hinge["child_body_mass"], abs=1e-9)


@pytest.mark.parametrize("name", NAMES)
def test_mass_agrees_with_revolve2_except_its_core(name, revolve2_reference):
    """Revolve2's URDF detour drops the core's mass, so MuJoCo gives it density-1000 mass
    (0.54 kg for spider); everything else weighs the same, and our core is CoreV1's 0.250 kg."""
    reference = revolve2_reference[name]
    body = standard_body(name)
    model = build_model(body).model
    core = model.body("core").id
    assert model.body_mass.sum() - model.body_mass[core] == pytest.approx(
        reference["total_mass"] - reference["core_mass"], abs=1e-9
    )
    assert model.body_mass[core] == pytest.approx(_rigid_core_mass(body.root), abs=1e-9)
    assert model.body_mass.sum() == pytest.approx(body.mass, abs=1e-9)


def _rigid_core_mass(module) -> float:
    """CoreV1's mass plus the bricks fused to it and the frames of the hinges hanging on that part."""
    mass = {"core": geometry.CORE_MASS, "brick": geometry.BRICK_MASS, "hinge": geometry.HINGE_FRAME_MASS}[module.type]
    if module.type == "hinge":
        return mass
    return mass + sum(_rigid_core_mass(child) for child in module.children.values())


@pytest.mark.parametrize("name", NAMES)
def test_robot_starts_with_its_lowest_point_on_the_ground_like_revolve2(name, revolve2_reference):
    model = build_model(standard_body(name)).model
    assert model.qpos0[2] == pytest.approx(revolve2_reference[name]["core_pos"][2], abs=1e-9)
    np.testing.assert_allclose(model.qpos0[3:7], [1.0, 0.0, 0.0, 0.0])  # facing +x, not turned


def test_every_body_rests_stably_for_two_seconds_with_zero_targets():
    robots = [build_model(standard_body(name)) for name in NAMES]
    controller = make_controller("decloco")
    with Engine(robots, config=SimulationConfig(seconds=2.0), threads=2) as engine:
        results = engine.run(controller, np.zeros((1, controller.num_params)), record_states=True)
    for episodes in results:
        assert not episodes.diverged.any(), episodes.body_name
        heights = episodes.states[0, :, 3]  # core z at every control step
        assert np.all(np.isfinite(heights))
        assert np.ptp(heights) < 0.005, episodes.body_name
        assert abs(episodes.displacement_x[0]) < 0.005, episodes.body_name


def test_model_has_the_specified_physics():
    model = build_model(standard_body("spider")).model
    assert model.opt.timestep == 0.001
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    np.testing.assert_allclose(model.opt.gravity, [0, 0, -9.81])
    np.testing.assert_allclose(model.actuator_gainprm[:, 0], geometry.SERVO_KP)
    np.testing.assert_allclose(model.actuator_biasprm[:, 1:3], [[-geometry.SERVO_KP, -geometry.SERVO_KV]] * model.nu)
    np.testing.assert_allclose(model.actuator_ctrlrange, [[-geometry.HINGE_RANGE, geometry.HINGE_RANGE]] * model.nu)
    np.testing.assert_allclose(model.actuator_forcerange, [[-geometry.SERVO_EFFORT, geometry.SERVO_EFFORT]] * model.nu)
    assert model.actuator_forcelimited.all()
    assert not build_model(standard_body("spider"), torque_limited=False).model.actuator_forcelimited.any()
    np.testing.assert_allclose(model.dof_armature[6:], geometry.HINGE_ARMATURE)
    np.testing.assert_allclose(model.jnt_range[1:], [[-geometry.HINGE_RANGE, geometry.HINGE_RANGE]] * model.nu)
    assert model.ncam == 1 and model.nlight >= 1


def test_servos_reach_targets_across_the_hinge_range():
    """Held at ±0.8 rad for 1 s, every hinge gets there (a range compiled as degrees stops them at ±1°)."""
    model = build_model(standard_body("spider")).model
    for target in (0.8, -0.8):
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        data.ctrl[:] = target
        for _ in range(1000):
            mujoco.mj_step(model, data)
        np.testing.assert_allclose(data.qpos[7:], target, atol=0.1)


def test_hinge_joints_are_in_canonical_order_each_inside_the_body_it_moves():
    body = standard_body("babya")
    model = build_model(body).model
    for index in range(body.num_hinges):
        joint = model.joint(f"hinge{index}")
        assert joint.id == index + 1
        assert model.body(joint.bodyid[0]).name == f"hinge{index}"
        assert model.actuator(f"servo{index}").trnid[0] == joint.id


def test_tree_distance_between_hinges_counts_modules():
    spider = standard_body("spider")
    # hinge 0: front hip; 1: front knee (hip, brick, knee); 2: right hip (through the core).
    assert spider.hinge_distances[0, 1] == 2
    assert spider.hinge_distances[0, 2] == 2
    assert spider.hinge_distances[1, 3] == 6
    insect = standard_body("insect")
    assert insect.hinge_distances[0, 1] == 1  # a hinge on a hinge


@pytest.mark.parametrize("name", NAMES)
def test_export_round_trips_through_plain_mujoco(name, tmp_path):
    body = standard_body(name)
    ours = build_model(body).model
    path = tmp_path / f"{name}.xml"
    path.write_text(export_xml(body))
    loaded = mujoco.MjModel.from_xml_path(str(path))
    assert (loaded.nbody, loaded.njnt, loaded.nu, loaded.ngeom) == (ours.nbody, ours.njnt, ours.nu, ours.ngeom)
    np.testing.assert_allclose(loaded.body_mass, ours.body_mass, atol=1e-9)
    np.testing.assert_allclose(loaded.qpos0, ours.qpos0, atol=1e-7)
    # MJCF text carries about 6 significant digits of each geom position.
    np.testing.assert_allclose(loaded.body_inertia, ours.body_inertia, rtol=1e-5, atol=1e-12)
    assert [loaded.joint(i).name for i in range(loaded.njnt)] == ["root"] + [f"hinge{i}" for i in range(body.num_hinges)]


def test_cli_exports_a_standard_body_and_a_body_file(run_cli, tmp_path):
    body_file = tmp_path / "twoleg.json"
    body_file.write_text(json.dumps({"tree": {"type": "core", "children": {
        "front": {"type": "hinge", "rotation_deg": 90, "children": {"attachment": {"type": "brick"}}},
        "back": {"type": "hinge"}}}}))
    for body, out in (("gecko", tmp_path / "gecko.xml"), (str(body_file), tmp_path / "twoleg.xml")):
        code, stdout, _ = run_cli("bodies", "export", body, "-o", str(out))
        assert code == 0 and "wrote" in stdout
        assert mujoco.MjModel.from_xml_path(str(out)).nu == resolve_body(body).num_hinges


def test_cli_lists_and_shows_bodies(run_cli):
    code, stdout, _ = run_cli("bodies", "list")
    assert code == 0
    assert all(name in stdout for name in NAMES)
    code, stdout, _ = run_cli("bodies", "show", "spider")
    assert code == 0 and "hinges 8, bricks 8" in stdout and "[hinge 7]" in stdout


def test_toml_body_file_is_accepted(tmp_path):
    path = tmp_path / "pair.toml"
    path.write_text(
        '[tree]\ntype = "core"\n[tree.children.front]\ntype = "hinge"\n'
        '[tree.children.left]\ntype = "hinge"\nrotation_deg = 90\n'
    )
    body = load_body_file(path)
    assert body.num_hinges == 2 and body.name == "pair"


def _core(children):
    return {"tree": {"type": "core", "children": children}}


MALFORMED = {
    "unknown module type": (_core({"front": {"type": "wheel"}}), "tree.children.front.type: unknown module type 'wheel'"),
    "unknown face": (_core({"top": {"type": "hinge"}}), "tree.children.top: a core has no face 'top'"),
    "face the brick lacks": (
        _core({"front": {"type": "hinge", "children": {"attachment": {"type": "brick", "children": {"back": {"type": "hinge"}}}}}}),
        "tree.children.front.children.attachment.children.back: a brick has no face 'back'",
    ),
    "face the hinge lacks": (
        _core({"front": {"type": "hinge", "children": {"front": {"type": "brick"}}}}),
        "tree.children.front.children.front: a hinge has no face 'front'",
    ),
    "two modules in one place": (
        _core({
            "front": {"type": "brick", "children": {"left": {"type": "brick", "children": {"left": {"type": "brick",
                      "children": {"left": {"type": "hinge"}}}}}}},
        }),
        "two modules in the same place",
    ),
    "no hinge": (_core({"front": {"type": "brick"}}), "the body has no hinge"),
    "rotation not a right angle": (_core({"front": {"type": "hinge", "rotation_deg": 45}}), "rotation_deg: must be a multiple of 90"),
    "rotation not a number": (_core({"front": {"type": "hinge", "rotation_deg": "quarter"}}), "rotation_deg: expected a number"),
    "root not a core": ({"tree": {"type": "brick"}}, "the root module must be \"core\""),
    "no tree": ({"body": {}}, "expected an object with a \"tree\" key"),
}


@pytest.mark.parametrize("case", MALFORMED)
def test_malformed_body_is_refused_with_one_line_naming_the_place(case, tmp_path, run_cli):
    document, expected = MALFORMED[case]
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(document))
    code, stdout, stderr = run_cli("bodies", "export", str(path), "-o", str(tmp_path / "out.xml"))
    assert code == 1
    assert expected in stderr and str(path) in stderr
    assert len(stderr.strip().splitlines()) == 1 and "Traceback" not in stderr
    assert not (tmp_path / "out.xml").exists()


def test_unreadable_and_invalid_files_are_refused(tmp_path, run_cli):
    missing = tmp_path / "missing.json"
    code, _, stderr = run_cli("bodies", "show", str(missing))
    assert code == 1 and "cannot read the body file" in stderr
    broken = tmp_path / "broken.json"
    broken.write_text('{"tree": {"type": "core",')
    code, _, stderr = run_cli("bodies", "show", str(broken))
    assert code == 1 and "not valid JSON (line 1" in stderr
    code, _, stderr = run_cli("bodies", "show", "nosuchbody")
    assert code == 1 and "unknown body 'nosuchbody'" in stderr


def test_counts_in_a_body_file_must_match_its_tree(tmp_path):
    path = tmp_path / "counted.json"
    path.write_text(json.dumps({"hinges": 3, **_core({"front": {"type": "hinge"}})}))
    with pytest.raises(Exception, match="hinges: the file says 3 but the tree has 1"):
        load_body_file(path)


def test_body_sets_expand_in_order_and_refuse_what_names_nothing(tmp_path):
    from decloco.bodies import BodyError, body_set, generate_bodies, standard_names

    names = lambda selection, training=("babya", "spider"): [b.name for b in body_set(selection, training)]
    assert names("standard") == list(standard_names())
    assert len(names("others")) == 16 and not set(names("others")) & {"babya", "insect", "spider", "ant", "babyb", "gecko"}
    assert names("train,test") == ["babya", "spider", "babyb", "gecko"]
    assert names("standard,-gecko,-babyb") == [n for n in standard_names() if n not in ("gecko", "babyb")]
    assert names("generated:3:7") == [b.name for b in generate_bodies(3, 7)]
    folder = tmp_path / "bodies"
    folder.mkdir()
    (folder / "b.json").write_text('{"tree": {"type": "core", "children": {"front": {"type": "hinge"}}}}')
    (folder / "a.json").write_text('{"tree": {"type": "core", "children": {"back": {"type": "hinge"}}}}')
    (folder / "notes.txt").write_text("not a body")
    assert names(str(folder)) == ["a", "b"]
    for bad, message in (("generated:3", "generated:N:S"), ("spider,-gecko", "cannot leave out 'gecko'"),
                         ("gecko,-gecko", "nothing is left"), ("nosuch", "unknown body"), ("spider,,gecko", "empty name"),
                         (str(tmp_path), "no .json or .toml")):
        with pytest.raises(BodyError, match=message):
            body_set(bad)


@needs_training
def test_a_run_trains_on_a_generated_set_and_evaluates_it_as_its_training_bodies(run_cli, tmp_path):
    import json as json_module

    from decloco.bodies import generate_bodies

    out = tmp_path / "run"
    code, _, err = run_cli("train", "--preset", "smoke", "--bodies", "generated:2:5", "--generations", "1",
                           "--threads", "2", "--out", str(out))
    assert code == 0, err
    assert 'bodies = ["generated:2:5"]' in (out / "config.toml").read_text()  # recorded as given: reproducible
    code, stdout, err = run_cli("evaluate", str(out), "--bodies", "train,gecko", "--deterministic", "--seconds", "0.2",
                                "--json")
    assert code == 0, err
    groups = json_module.loads(stdout)["groups"]
    assert groups["train"] == [b.name for b in generate_bodies(2, 5)] and groups["test"] == ["gecko"]


def test_a_mirrored_body_is_a_valid_body_whose_rest_layout_is_the_original_reflected():
    """Every standard body and 20 generated ones: the mirror builds, each hinge sits where its
    twin sits with y negated and turns about the reflected axis (up to its sign); the mirror's
    mirror is the body itself."""
    from decloco.bodies import body_from_tree, body_set, hinge_layout, mirrored
    from decloco.bodies.tree import mirrored_path

    # Turned bricks with side children (no standard or generated body has one): a turn kept as it
    # was would hang the left hinge below the brick in the mirror instead of above it.
    turned = body_from_tree("turned", {"type": "core", "children": {
        "front": {"type": "brick", "rotation_deg": 90, "children": {
            "left": {"type": "hinge", "children": {"attachment": {"type": "brick"}}},
            "front": {"type": "hinge", "rotation_deg": 90}}},
        "right": {"type": "hinge", "rotation_deg": 270, "children": {"attachment": {"type": "brick", "rotation_deg": 90,
                                                                                  "children": {"right": {"type": "hinge"}}}}}}})
    for body in [turned, *body_set("standard,generated:20:5")]:
        twin = mirrored(body)
        assert twin.name == f"{body.name}-mirror" and twin.num_hinges == body.num_hinges
        ours, theirs = hinge_layout(build_model(body)), hinge_layout(build_model(twin))
        back = mirrored(twin)  # the same tree again, its turns written modulo 360 degrees
        assert back.hinge_paths == body.hinge_paths and twin.mass == body.mass
        np.testing.assert_allclose(hinge_layout(build_model(back)).position, ours.position, atol=1e-12)
        index = {path: i for i, path in enumerate(twin.hinge_paths)}
        order = [index[mirrored_path(path)] for path in body.hinge_paths]
        reflect = np.array([1.0, -1.0, 1.0])
        np.testing.assert_allclose(theirs.position[order] * reflect, ours.position, atol=1e-12, err_msg=body.name)
        axis = theirs.axis[order] * reflect
        assert np.allclose(np.abs(np.sum(axis * ours.axis, axis=1)), 1.0, atol=1e-12), body.name


def test_mirrored_sets_put_each_mirror_beside_its_body_and_a_mirror_can_be_named():
    from decloco.bodies import BodyError, body_set

    assert [body.name for body in body_set("mirrored:train")] == [
        "babya", "babya-mirror", "insect", "insect-mirror", "spider", "spider-mirror", "ant", "ant-mirror"]
    assert [body.name for body in body_set("gecko-mirror,mirrored:gen-9-0003")] == [
        "gecko-mirror", "gen-9-0003", "gen-9-0003-mirror"]
    assert len(body_set("mirrored:generated:5:1")) == 10
    for bad, message in (("mirrored:", "mirrored:TOKEN"), ("mirrored:nobody", "nobody"), ("nobody-mirror", "nobody")):
        with pytest.raises(BodyError, match=message):
            body_set(bad)
