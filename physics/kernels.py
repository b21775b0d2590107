"""Warp kernels of the transport scene. Inputs first, outputs last; inactive entries return early.

Index conventions: robots are numbered ``env * 2 + i`` (i = 0 leader, 1 follower); contact flags
``env * 3 + slot`` with slot 0 = robot 0 touches the box, 1 = robot 1 touches the box, 2 = the robots
touch each other. Spatial vectors are Newton's (linear, angular); wrenches are (force, torque) in the
world frame about the body's centre of mass, which is the body origin for every body of this scene.
"""

from __future__ import annotations

import warp as wp

from physics.observations import BOX, LANDMARK0, ROBOT0, goal_of, planar, yaw_of
from physics.rewards import object_goal_reward, robot_object_reward, termination_reward

ROLE_OTHER = wp.constant(0)
ROLE_BOX = wp.constant(1)
ROLE_ROBOT0 = wp.constant(2)
ROLE_ROBOT1 = wp.constant(3)


@wp.func
def shape_command(target: wp.vec3, previous: wp.vec3, envelope: wp.vec3, command_tau: float, accel_limit: float,
                  yaw_accel_limit: float, dt: float) -> wp.vec3:
    """The legged trot's command shaping over one substep ``dt`` [s]: ``target`` (vx, vy [m/s], wz [rad/s])
    scaled onto the ellipsoid of semi-axes ``envelope`` when outside it, then a first-order filter of time
    constant ``command_tau`` [s] from ``previous``, its change bounded by ``accel_limit`` [m/s^2] (vx, vy)
    and ``yaw_accel_limit`` [rad/s^2] times dt. The trot (:func:`physics.legged.trot_controller`) and the
    base drive with ``EnvConfig.command_shaping='trot'`` both call it."""
    reach = wp.length(wp.cw_div(target, envelope))
    if reach > 1.0:
        target = target / reach
    step = (target - previous) * wp.min(dt / command_tau, 1.0)
    da = accel_limit * dt
    dw = yaw_accel_limit * dt
    return previous + wp.vec3(wp.clamp(step[0], -da, da), wp.clamp(step[1], -da, da), wp.clamp(step[2], -dw, dw))


@wp.kernel
def base_robot_drive(
    body_q: wp.array[wp.transform],
    body_qd: wp.array[wp.spatial_vector],
    commands: wp.array[wp.vec3],
    robot_body: wp.array[wp.int32],
    mass: float,
    inertia: wp.vec3,
    tau: float,
    traction_limit: float,
    yaw_torque_limit: float,
    stance_height: float,
    height_stiffness: float,
    height_damping: float,
    tilt_stiffness: float,
    tilt_damping: float,
    tilt_torque_limit: float,
    fall_tilt: float,
    gravity: float,
    dt: float,
    observer_tau: float,
    load_gain: float,
    shaping: int,
    envelope: wp.vec3,
    command_tau: float,
    accel_limits: wp.vec2,
    drive_prev_v: wp.array[wp.vec3],
    drive_prev_f: wp.array[wp.vec3],
    drive_load: wp.array[wp.vec3],
    drive_command: wp.array[wp.vec3],
    body_f: wp.array[wp.spatial_vector],
    drive_prev_v_out: wp.array[wp.vec3],
    drive_prev_f_out: wp.array[wp.vec3],
    drive_load_out: wp.array[wp.vec3],
    drive_command_out: wp.array[wp.vec3],
):
    """Locomotion layer of the single-body robot.

    commands [N*2] (vx, vy [m/s] base frame, wz [rad/s]). Planar force m (v_cmd - v) / tau limited to
    the traction limit [N], yaw torque I_zz (wz_cmd - wz) / tau limited to yaw_torque_limit [N m],
    a one-sided height spring-damper about stance_height [m] (legs push, never pull) and a saturated
    roll/pitch restoring torque. A fallen robot (tilt > fall_tilt) or one lifted off the ground
    gets no leg forces.

    A disturbance observer makes the tracking hold under load, as a legged velocity controller
    does: the planar load (fx, fy, tz) on the robot is estimated from the last substep's velocity
    change and applied effort, low-passed with time constant observer_tau [s], and compensated, so
    the free response is first order with time constant tau and a pushing robot keeps its commanded
    speed until the traction limit. drive_prev_v / drive_prev_f / drive_load [N*2] hold the
    observer's state (planar velocity, applied effort, load estimate) before the substep, the
    ``_out`` arrays receive it after. The environment passes the same arrays for both (each thread
    reads its entry before writing it); a differentiable rollout passes one set per substep, since
    a ``wp.Tape`` cannot replay a kernel whose inputs were overwritten.

    ``load_gain`` scales the compensation of the load estimate: 1 (the default model) keeps the commanded
    speed under a push, 0 leaves the push to slow the robot (the estimate is still written, the
    force-feedback follower's sensor).

    With ``shaping`` 1 the command first passes the legged trot's command shaping
    (:func:`shape_command`, with the numbers of :class:`physics.legged.LeggedRobotParams`): scaled onto the ellipsoid of
    semi-axes ``envelope`` (vx, vy [m/s], wz [rad/s]) when outside it, then a first-order filter of
    time constant ``command_tau`` [s] whose change per substep is bounded by ``accel_limits`` (planar
    [m/s^2], yaw [rad/s^2]) times dt; ``drive_command`` / ``drive_command_out`` [N*2] hold the
    filtered command. With ``shaping`` 0 the command is used as given and the filter state is copied.
    """
    tid = wp.tid()
    b = robot_body[tid]
    X = body_q[b]
    p = wp.transform_get_translation(X)
    q = wp.transform_get_rotation(X)
    v = wp.spatial_top(body_qd[b])
    w = wp.spatial_bottom(body_qd[b])
    c = commands[tid]
    if shaping != 0:
        c = shape_command(c, drive_command[tid], envelope, command_tau, accel_limits[0], accel_limits[1], dt)
        drive_command_out[tid] = c
    else:
        drive_command_out[tid] = drive_command[tid]
    up = wp.quat_rotate(q, wp.vec3(0.0, 0.0, 1.0))
    if up[2] < wp.cos(fall_tilt) or p[2] > stance_height + 0.15:
        drive_prev_v_out[tid] = wp.vec3(v[0], v[1], w[2])
        drive_prev_f_out[tid] = wp.vec3(0.0)
        drive_load_out[tid] = wp.vec3(0.0)
        return

    # disturbance observer: load = M dv/dt - applied effort, low-passed
    v_planar = wp.vec3(v[0], v[1], w[2])
    inertia_planar = wp.vec3(mass, mass, inertia[2])
    measured = wp.cw_mul(inertia_planar, v_planar - drive_prev_v[tid]) / dt - drive_prev_f[tid]
    load = drive_load[tid] + (dt / observer_tau) * (measured - drive_load[tid])

    fwd = wp.quat_rotate(q, wp.vec3(1.0, 0.0, 0.0))
    yaw = wp.atan2(fwd[1], fwd[0])
    cy = wp.cos(yaw)
    sy = wp.sin(yaw)
    fx = mass * (cy * c[0] - sy * c[1] - v[0]) / tau - load_gain * load[0]
    fy = mass * (sy * c[0] + cy * c[1] - v[1]) / tau - load_gain * load[1]
    f_sq = fx * fx + fy * fy
    if f_sq > traction_limit * traction_limit:
        scale = traction_limit / wp.sqrt(f_sq)
        fx = fx * scale
        fy = fy * scale
    tz = wp.clamp(inertia[2] * (c[2] - w[2]) / tau - load_gain * load[2], -yaw_torque_limit, yaw_torque_limit)
    drive_prev_v_out[tid] = v_planar
    drive_prev_f_out[tid] = wp.vec3(fx, fy, tz)
    drive_load_out[tid] = load

    fz = wp.clamp(
        mass * gravity + height_stiffness * (stance_height - p[2]) - height_damping * v[2],
        0.0,
        3.0 * mass * gravity,
    )
    # cross(up, e_z) has magnitude sin(tilt) and points along the righting axis; smooth at upright.
    w_tilt = wp.vec3(w[0], w[1], 0.0)
    t_rp = tilt_stiffness * wp.cross(up, wp.vec3(0.0, 0.0, 1.0)) - tilt_damping * w_tilt
    t_sq = wp.dot(t_rp, t_rp)
    if t_sq > tilt_torque_limit * tilt_torque_limit:
        t_rp = t_rp * (tilt_torque_limit / wp.sqrt(t_sq))

    wp.atomic_add(body_f, b, wp.spatial_vector(wp.vec3(fx, fy, fz), t_rp + wp.vec3(0.0, 0.0, tz)))


@wp.kernel
def contact_flags(
    contact_count: wp.array[wp.int32],
    contact_shape0: wp.array[wp.int32],
    contact_shape1: wp.array[wp.int32],
    contact_point0: wp.array[wp.vec3],
    contact_point1: wp.array[wp.vec3],
    contact_normal: wp.array[wp.vec3],
    contact_margin0: wp.array[float],
    contact_margin1: wp.array[float],
    body_q: wp.array[wp.transform],
    shape_body: wp.array[wp.int32],
    shape_role: wp.array[wp.int32],
    shape_env: wp.array[wp.int32],
    touch_distance: float,
    contact_capacity: wp.int32,
    flags: wp.array[wp.int32],
    overflow: wp.array[wp.int32],
):
    """Mark robot-box and robot-robot pairs whose Newton contact gap is below touch_distance [m].

    The signed gap is computed as Newton's SemiImplicit contact kernel does (contact points in the
    bodies' frames, shifted by the shapes' margins along the normal). ``overflow[0]`` keeps the
    largest contact count seen above ``contact_capacity`` (Newton counts the contacts it could not
    store, and drops them).
    """
    tid = wp.tid()
    if tid == 0 and contact_count[0] > contact_capacity:
        wp.atomic_max(overflow, 0, contact_count[0])
    if tid >= contact_count[0]:
        return
    sa = contact_shape0[tid]
    sb = contact_shape1[tid]
    if sa < 0 or sb < 0:
        return
    ra = shape_role[sa]
    rb = shape_role[sb]
    if ra == ROLE_OTHER or rb == ROLE_OTHER or ra == rb:
        return
    slot = int(2)
    if ra == ROLE_BOX or rb == ROLE_BOX:
        slot = wp.max(ra, rb) - ROLE_ROBOT0
    n = -contact_normal[tid]
    pa = wp.transform_point(body_q[shape_body[sa]], contact_point0[tid]) - contact_margin0[tid] * n
    pb = wp.transform_point(body_q[shape_body[sb]], contact_point1[tid]) + contact_margin1[tid] * n
    if wp.dot(n, pa - pb) < touch_distance:
        flags[shape_env[sa] * 3 + slot] = 1


@wp.kernel
def latch_on_contact(
    flags: wp.array[wp.int32],
    body_q: wp.array[wp.transform],
    box_body: wp.array[wp.int32],
    robot_body: wp.array[wp.int32],
    latched: wp.array[wp.int32],
    rel_pose: wp.array[wp.transform],
):
    """Attached mode: a robot that touches the box is joined to it at the current relative pose."""
    tid = wp.tid()
    if latched[tid] != 0:
        return
    env = tid / 2
    if flags[env * 3 + tid % 2] == 0:
        return
    latched[tid] = 1
    rel_pose[tid] = wp.transform_multiply(wp.transform_inverse(body_q[box_body[tid]]), body_q[robot_body[tid]])


@wp.kernel
def hold_attachment(
    body_q: wp.array[wp.transform],
    body_qd: wp.array[wp.spatial_vector],
    latched: wp.array[wp.int32],
    rel_pose: wp.array[wp.transform],
    box_body: wp.array[wp.int32],
    robot_body: wp.array[wp.int32],
    body_mass: wp.array[float],
    k_lin_per_kg: float,
    d_lin_per_kg: float,
    k_rot_per_kg: float,
    d_rot_per_kg: float,
    body_f: wp.array[wp.spatial_vector],
):
    """Stiff planar spring-damper that holds a latched robot at its relative pose on the box.

    It constrains the planar degrees of freedom (x, y, yaw) of the robot relative to the box, the
    rigid-contact assumption of planar transport models; height, roll and pitch stay with each
    body's own support (the robot's stance, the box's ground contact), except that the box may not
    rise above its latched height (one-sided vertical spring-damper, same gains). Equal and
    opposite wrenches: force k_lin e + d_lin (v_box_at_robot - v_robot) [N] at the robot's centre of
    mass (so the box also feels its pitch/roll moment), yaw torque k_rot theta_z + d_rot (wz_box - wz_robot) [N m].
    The gains are per kg of box mass: the box's effective mass at the attachment sets the stable range.
    """
    tid = wp.tid()
    if latched[tid] == 0:
        return
    bb = box_body[tid]
    rb = robot_body[tid]
    m = body_mass[bb]
    k_lin = k_lin_per_kg * m
    d_lin = d_lin_per_kg * m
    k_rot = k_rot_per_kg * m
    d_rot = d_rot_per_kg * m
    xb = body_q[bb]
    xr = body_q[rb]
    target = wp.transform_multiply(xb, rel_pose[tid])
    pb = wp.transform_get_translation(xb)
    pr = wp.transform_get_translation(xr)
    r = pr - pb
    vb = wp.spatial_top(body_qd[bb])
    wb = wp.spatial_bottom(body_qd[bb])
    vr = wp.spatial_top(body_qd[rb])
    wr = wp.spatial_bottom(body_qd[rb])
    e = wp.transform_get_translation(target) - pr
    dv = vb + wp.cross(wb, r) - vr
    # Vertically the latch is one-sided: it stops the box riding up above its latched height (a box
    # squeezed between two latched robots is otherwise wedged upwards until it flies off), and never
    # carries the box's weight, which stays on its ground contact.
    hold_down = wp.max(k_lin * e[2] + d_lin * dv[2], 0.0)  # up on the robot, down on the box
    if e[2] <= 0.0:
        hold_down = 0.0
    force = wp.vec3(k_lin * e[0] + d_lin * dv[0], k_lin * e[1] + d_lin * dv[1], hold_down)
    q_err = wp.mul(wp.transform_get_rotation(target), wp.quat_inverse(wp.transform_get_rotation(xr)))
    sign = 1.0
    if q_err[3] < 0.0:
        sign = -1.0
    torque = wp.vec3(0.0, 0.0, k_rot * 2.0 * sign * q_err[2] + d_rot * (wb[2] - wr[2]))
    wp.atomic_add(body_f, rb, wp.spatial_vector(force, torque))
    wp.atomic_add(body_f, bb, wp.spatial_vector(-force, -torque - wp.cross(r, force)))


@wp.kernel
def write_box_params(
    mass: wp.array[float],
    friction: wp.array[float],
    robot_box_friction: wp.array[float],
    box_body: wp.array[wp.int32],
    ground_shape: wp.array[wp.int32],
    box_shape: wp.array[wp.int32],
    robot0_shape: wp.array[wp.int32],
    robot1_shape: wp.array[wp.int32],
    scenery_shape: wp.array[wp.int32],
    scenery_count: int,
    inertia_per_kg: wp.mat33,
    friction_gain_per_kg: float,
    stiffness_per_kg: float,
    damping_per_kg: float,
    body_mass: wp.array[float],
    body_inv_mass: wp.array[float],
    body_inertia: wp.array[wp.mat33],
    body_inv_inertia: wp.array[wp.mat33],
    shape_kf: wp.array[float],
    shape_mu: wp.array[float],
    shape_ke: wp.array[float],
    shape_kd: wp.array[float],
):
    """Write each environment's box mass [kg] and box-ground / robot-box friction [-] into the model.

    One thread per environment. The inertia is inertia_per_kg [m^2] times the mass (uniform
    density); the ground's and box's friction gain kf, stiffness ke and damping kd are their per-kg
    constants times the mass (see ``physics.scene``). Newton averages a pair's per-shape values, so the
    ground and the box get ``friction`` and the robots 2 robot_box_friction - friction. The
    scenery (``scenery_count`` shapes from ``scenery_shape[e]``: landmarks and props) gets
    ``friction`` too, as :func:`physics.scene.build_scene` builds it. Written as
    a kernel so that a ``wp.Tape`` carries gradients from the model arrays back to mass and friction.
    """
    e = wp.tid()
    m = mass[e]
    b = box_body[e]
    inertia = inertia_per_kg * m
    body_mass[b] = m
    body_inv_mass[b] = 1.0 / m
    body_inertia[b] = inertia
    body_inv_inertia[b] = wp.inverse(inertia)
    kf = friction_gain_per_kg * m
    shape_kf[ground_shape[e]] = kf
    shape_kf[box_shape[e]] = kf
    shape_ke[ground_shape[e]] = stiffness_per_kg * m
    shape_ke[box_shape[e]] = stiffness_per_kg * m
    shape_kd[ground_shape[e]] = damping_per_kg * m
    shape_kd[box_shape[e]] = damping_per_kg * m
    mu = friction[e]
    mu_robot = 2.0 * robot_box_friction[e] - mu
    shape_mu[ground_shape[e]] = mu
    shape_mu[box_shape[e]] = mu
    shape_mu[robot0_shape[e]] = mu_robot
    shape_mu[robot1_shape[e]] = mu_robot
    for k in range(scenery_count):
        shape_mu[scenery_shape[e] + k] = mu


# ---------------------------------------------------------------------------------- task layer
# The step's non-physics work (commands, rewards, terminations, resets) in a few kernels, one thread
# per environment, so that the CUDA graph of a step is dominated by the physics, not by launches.


@wp.kernel
def prepare_commands(
    actions: wp.array3d[wp.float32],
    action_limit: wp.vec3,
    commands: wp.array[wp.vec3],
    bad_actions: wp.array[wp.bool],
):
    """Commands [N*2] from actions [N, 2, 3] clipped to +-action_limit; a robot whose action has a
    NaN or inf gets a zero command, and its environment is flagged in ``bad_actions`` [N] (or-ed in)."""
    env, i = wp.tid()
    cmd = wp.vec3(0.0)
    finite = True
    for k in range(3):
        a = actions[env, i, k]
        if not wp.isfinite(a):
            finite = False
        cmd[k] = wp.clamp(a, -action_limit[k], action_limit[k])
    if not finite:
        cmd = wp.vec3(0.0)
        bad_actions[env] = True
    commands[env * 2 + i] = cmd


@wp.func
def finite_body(q: wp.transform, qd: wp.spatial_vector) -> bool:
    ok = True
    for k in range(7):
        ok = ok and wp.isfinite(q[k])
    for k in range(6):
        ok = ok and wp.isfinite(qd[k])
    return ok


@wp.kernel
def evaluate_step(
    body_q: wp.array2d[wp.transform],
    body_qd: wp.array2d[wp.spatial_vector],
    goal_pos: wp.array2d[wp.vec2],
    goal_index: wp.array2d[wp.int64],
    flags: wp.array2d[wp.int32],
    latched: wp.array2d[wp.int32],
    downed: wp.array2d[wp.int32],
    max_episode_steps: wp.int64,
    fall_tilt: float,
    robot_weights: wp.vec2,
    episode_step: wp.array[wp.int64],
    bad_state: wp.array[wp.bool],
    reward: wp.array2d[wp.float32],
    r_rob: wp.array2d[wp.float32],
    r_obj: wp.array[wp.float32],
    r_term: wp.array2d[wp.float32],
    terminated: wp.array[wp.bool],
    truncated: wp.array[wp.bool],
    fallen: wp.array2d[wp.bool],
    collided: wp.array[wp.bool],
    box_contact: wp.array2d[wp.bool],
    object_pose: wp.array2d[wp.float32],
    goal_xy: wp.array2d[wp.float32],
    done: wp.array[wp.bool],
):
    """After the physics of a step, per environment: count the step (``episode_step`` [N] += 1), flag
    a non-finite state (``bad_state`` [N], or-ed in), and write the outcome.

    Terminated: a robot's tilt (angle of its up axis to the vertical) exceeds ``fall_tilt`` [rad], its
    trunk or hips touch the ground (``downed`` [N, 2], the legged model), or the robots touched (contact flag slot 2); truncated: the time-out and not terminated; done: either.
    Rewards [N, 2] = r_rob_i + r_obj + r_term_i (:mod:`physics.rewards`), each term written too.
    Also box_contact [N, 2] (touched during the step or latched), object_pose [N, 3] (x, y [m], yaw
    [rad]) and goal_xy [N, 2], the leader's goal [m].
    """
    env = wp.tid()
    nonfinite = int(0)
    for b in range(body_q.shape[1]):
        if not finite_body(body_q[env, b], body_qd[env, b]):
            nonfinite += 1
    if nonfinite > 0:
        bad_state[env] = True
    steps = episode_step[env] + wp.int64(1)
    episode_step[env] = steps

    box = body_q[env, BOX]
    obj_xy = planar(wp.transform_get_translation(box))
    goal = goal_of(goal_pos, goal_index, env, 0)
    any_fallen = bool(False)
    for i in range(2):
        q = wp.transform_get_rotation(body_q[env, ROBOT0 + i])
        up_z = 1.0 - 2.0 * (q[0] * q[0] + q[1] * q[1])
        f = wp.acos(wp.clamp(up_z, -1.0, 1.0)) > fall_tilt or downed[env, i] != 0
        fallen[env, i] = f
        any_fallen = any_fallen or f
        box_contact[env, i] = flags[env, i] != 0 or latched[env, i] != 0
    hit = flags[env, 2] != 0
    term = any_fallen or hit
    trunc = steps >= max_episode_steps and not term
    collided[env] = hit
    terminated[env] = term
    truncated[env] = trunc
    done[env] = term or trunc

    r_goal = object_goal_reward(obj_xy, goal)
    r_obj[env] = r_goal
    for i in range(2):
        X = body_q[env, ROBOT0 + i]
        r = robot_object_reward(planar(wp.transform_get_translation(X)), yaw_of(wp.transform_get_rotation(X)), obj_xy, robot_weights[i])
        t = termination_reward(term)
        r_rob[env, i] = r
        r_term[env, i] = t
        reward[env, i] = r + r_goal + t
    object_pose[env, 0] = obj_xy[0]
    object_pose[env, 1] = obj_xy[1]
    object_pose[env, 2] = yaw_of(wp.transform_get_rotation(box))
    goal_xy[env, 0] = goal[0]
    goal_xy[env, 1] = goal[1]


@wp.func
def yaw_transform(x: float, y: float, z: float, yaw: float) -> wp.transform:
    return wp.transform(wp.vec3(x, y, z), wp.quat(0.0, 0.0, wp.sin(0.5 * yaw), wp.cos(0.5 * yaw)))


@wp.kernel
def write_reset_state(
    mask: wp.array[wp.bool],
    object_pose: wp.array2d[wp.float32],
    robot_pose: wp.array3d[wp.float32],
    goal_pos_new: wp.array3d[wp.float32],
    goal_index_new: wp.array2d[wp.int64],
    box_z: float,
    robot_z: float,
    landmark_z: float,
    body_q: wp.array2d[wp.transform],
    body_qd: wp.array2d[wp.spatial_vector],
    goal_pos: wp.array2d[wp.vec2],
    goal_index: wp.array2d[wp.int64],
    latched: wp.array2d[wp.int32],
    episode_step: wp.array[wp.int64],
):
    """Place, at rest, the object [N, 3] and robots [N, 2, 3] (x, y [m], yaw [rad]) and the landmarks
    [N, G, 2] [m] of the environments in ``mask`` [N]; the body heights are box_z, robot_z and
    landmark_z [m]. Also sets their goal_index [N, 2], unlatches the robots and zeroes the step count."""
    env = wp.tid()
    if not mask[env]:
        return
    body_q[env, BOX] = yaw_transform(object_pose[env, 0], object_pose[env, 1], box_z, object_pose[env, 2])
    for i in range(2):
        body_q[env, ROBOT0 + i] = yaw_transform(robot_pose[env, i, 0], robot_pose[env, i, 1], robot_z, robot_pose[env, i, 2])
        goal_index[env, i] = goal_index_new[env, i]
        latched[env, i] = 0
    for g in range(goal_pos.shape[1]):
        xy = wp.vec2(goal_pos_new[env, g, 0], goal_pos_new[env, g, 1])
        goal_pos[env, g] = xy
        body_q[env, LANDMARK0 + g] = yaw_transform(xy[0], xy[1], landmark_z, 0.0)
    for b in range(body_qd.shape[1]):
        body_qd[env, b] = wp.spatial_vector()
    episode_step[env] = wp.int64(0)
