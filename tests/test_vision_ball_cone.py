"""The ball from its silhouette cone: the fit against its closed form, and a near ball
cut by the image edge placed against the renderer's ray-cast sphere."""

import jax
import jax.numpy as jnp
import numpy as np

from aibojax import field as fieldlib
from aibojax.agent.sensors import body_height, camera_in_robot_frame
from aibojax.robot import constants as C
from aibojax.robot.head import look_at
from aibojax.sim.closed_loop import robot_from_body
from aibojax.vision import camera, objects, pipeline, render

R = fieldlib.DEFAULT_FIELD.ball_radius


def _cone_points(axis, half, phis, pose):
    """Image points (N, 2) of rays at angle ``half`` about ``axis`` (camera frame)."""
    axis = axis / np.linalg.norm(axis)
    e1 = np.cross(axis, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    rays = (np.cos(half) * axis + np.sin(half) * (np.cos(phis)[:, None] * e1
                                                  + np.sin(phis)[:, None] * e2))
    return np.asarray(camera.ground_to_pixel(pose, jnp.asarray(
        pose[:3, 3] + rays @ np.asarray(pose[:3, :3]).T, jnp.float32))[0])


def test_cone_fit_recovers_axis_and_half_angle_from_an_arc():
    """Points on a third of the outline of a cone off the image centre give its axis
    and half-angle (the closed form it was drawn from) to a small fraction of a pixel."""
    pose = np.eye(4, dtype=np.float32)
    axis = np.array([0.35, -0.2, -1.0])
    half = 0.3
    phis = np.linspace(0.2, 0.2 + 2 * np.pi / 3, objects.NUM_BINS)
    pts = _cone_points(axis, half, phis, pose)
    got, got_half, ok = objects.fit_ball_cone(jnp.asarray(pose), jnp.asarray(pts, jnp.float32),
                                              jnp.ones(objects.NUM_BINS, bool))
    assert bool(ok)
    np.testing.assert_allclose(np.asarray(got), axis / np.linalg.norm(axis), atol=2e-4)
    np.testing.assert_allclose(float(got_half), half, atol=2e-4)
    # Two points (the rest flagged missing) do not determine a cone.
    few = jnp.arange(objects.NUM_BINS) < 2
    assert not bool(objects.fit_ball_cone(jnp.asarray(pose), jnp.asarray(pts, jnp.float32),
                                          few)[2])


def _near_ball_frames(balls, looks):
    """Truth class images and camera poses of a standing robot whose head looks at the
    ground points ``looks`` (N, 2) with the ball at ``balls`` (N, 2), robot frame."""
    legs = jnp.asarray(C.STAND_LEG_JOINTS, jnp.float32)
    g = jnp.array([0.0, 0.0, -1.0])
    body = robot_from_body(g, body_height(legs, g))
    params = render.default_render_params()

    def one(ball, look, key):
        cam = camera_in_robot_frame(legs, look_at(look, body)[0], g)
        scene = render.Scene(robot_pose=jnp.zeros(3), robot_from_camera=cam,
                             ball=jnp.append(ball, R), robots=jnp.full((1, 3), 10.0),
                             robot_team=jnp.zeros(1, jnp.int32),
                             robot_mask=jnp.zeros(1, bool), gain=jnp.ones(()))
        frame = render.render(scene, params, key)
        return frame.truth.classes, cam, frame.truth.ball_visible

    keys = jax.random.split(jax.random.key(0), len(balls))
    return jax.jit(jax.vmap(one))(jnp.asarray(balls, jnp.float32),
                                  jnp.asarray(looks, jnp.float32), keys)


def test_near_ball_cut_by_the_image_edge_is_placed_within_3_mm():
    """A ball at the forward kick's spot with the head aimed 2-3.5 cm beside it (as it
    is while the tracked ball lags): a third to two thirds of it in the image. The ball
    on the cone's axis lies within 3 mm of the renderer's; the ray through the centre of
    the circle fitted in the image (what the pipeline used before) misses by 1-3 cm."""
    balls = np.array([[0.15, 0.097], [0.17, 0.11], [0.15, 0.08], [0.17, 0.097]])
    looks = balls + np.array([[0.0, -0.035], [0.0, -0.035], [0.0, -0.02], [-0.02, -0.03]])
    classes, poses, visible = _near_ball_frames(balls, looks)
    assert np.all(np.asarray(visible) < 0.7) and np.all(np.asarray(visible) > 0.2)
    percepts = jax.jit(jax.vmap(lambda c, p: pipeline.perceive_classes(c, p)[0]))(classes, poses)
    err = np.linalg.norm(np.asarray(percepts.ball.position)[:, :2] - balls, axis=-1)
    assert np.all(np.asarray(percepts.ball.found))
    assert err.max() < 0.003, err
    centre, _ = jax.vmap(lambda p, c: camera.pixel_to_plane(p, c, R))(
        poses, percepts.ball.centre)
    circle_err = np.linalg.norm(np.asarray(centre)[:, :2] - balls, axis=-1)
    assert circle_err.min() > 0.01, circle_err
