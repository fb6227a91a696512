#!/usr/bin/env python3
"""Writes the robot descriptions of datasets/robots/ (URDF + .limits.yaml) from published numbers.

Run from anywhere: `python3 datasets/robots/make_robots.py`. The generated files are committed; this script
is their source of truth, and every number below names its source. "robots.md" is
../shared/reference/robots.md (a digest of the manufacturers' documents and the identification literature).

Frames: the UR5e links are placed so that joint i rotates about z of link i and link i's frame is the DH
frame i-1 rotated by q_i (so UR's standard DH applies unchanged: base_link = DH frame 0, tool0 = DH frame 6);
the Panda links are Franka's modified-DH frames (as in Franka's own URDF). The SCARA is synthetic.
"""
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))
PI = math.pi


# ---- tiny 4x4 / 3x3 helpers (no numpy on the build machines) ----
def matmul(A, B):
    return [[sum(A[i][k] * B[k][j] for k in range(len(B))) for j in range(len(B[0]))] for i in range(len(A))]


def transpose(A):
    return [list(r) for r in zip(*A)]


def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return [[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]]


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return [[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]


def trans(x, y, z):
    return [[1, 0, 0, x], [0, 1, 0, y], [0, 0, 1, z], [0, 0, 0, 1]]


def rot3(T):
    return [row[:3] for row in T[:3]]


def apply(T, p):
    return [sum(T[i][k] * p[k] for k in range(3)) + T[i][3] for i in range(3)]


def rpy_of(T):
    R = rot3(T)
    pitch = math.asin(max(-1.0, min(1.0, -R[2][0])))
    if abs(math.cos(pitch)) > 1e-9:
        roll = math.atan2(R[2][1], R[2][2])
        yaw = math.atan2(R[1][0], R[0][0])
    else:
        roll = math.atan2(-R[1][2], R[1][1])
        yaw = 0.0
    return roll, pitch, yaw


def fmt(v):
    out = []
    for x in v:
        x = 0.0 if abs(x) < 1e-15 else x
        out.append(repr(round(x, 15)))
    return " ".join(out)


def origin(T):
    return f'<origin xyz="{fmt([T[0][3], T[1][3], T[2][3]])}" rpy="{fmt(rpy_of(T))}"/>'


def inertia_xml(mass, com, I, note):
    return (f'    <!-- {note} -->\n    <inertial>\n      <origin xyz="{fmt(com)}" rpy="0 0 0"/>\n'
            f'      <mass value="{mass!r}"/>\n'
            f'      <inertia ixx="{I[0][0]!r}" ixy="{I[0][1]!r}" ixz="{I[0][2]!r}" iyy="{I[1][1]!r}" '
            f'iyz="{I[1][2]!r}" izz="{I[2][2]!r}"/>\n    </inertial>\n')


def rotate_inertia(R, I):
    out = matmul(matmul(R, I), transpose(R))
    return [[round(out[i][j], 15) for j in range(3)] for i in range(3)]


def shape_xml(kind, T, **dims):
    if kind == "sphere":
        g = f'<sphere radius="{dims["radius"]!r}"/>'
    elif kind == "box":
        g = f'<box size="{fmt(dims["size"])}"/>'
    else:
        g = f'<{kind} radius="{dims["radius"]!r}" length="{dims["length"]!r}"/>'
    return f'    <collision>\n      {origin(T)}\n      <geometry>{g}</geometry>\n    </collision>\n'


def box_inertia(m, x, y, z):
    return [[m * (y * y + z * z) / 12, 0, 0], [0, m * (x * x + z * z) / 12, 0], [0, 0, m * (x * x + y * y) / 12]]


def cylinder_inertia_z(m, r, h):
    ixx = m * (3 * r * r + h * h) / 12
    return [[ixx, 0, 0], [0, ixx, 0], [0, 0, m * r * r / 2]]


# ---- end effectors (synthetic, not from robots.md: plausible catalogue-class numbers) ----
TOOLS = {
    "vacuum": dict(
        note="SYNTHETIC vacuum-cup tool (not from robots.md): 0.35 kg; a body of radius 0.02 m from the flange "
        "down to 0.112 m (a capsule: its lower end is rounded), a cup of radius 0.005 m (a 10 mm suction cup) "
        "0.018 m long below it; TCP at the cup lip 0.13 m from the flange. The collision shapes end at the "
        "lip, so that the tool's spheres do not reach into neighbouring parts below the contact. The SimCell "
        "derives the detector's end-effector model from these shapes.",
        mass=0.35, com=[0, 0, 0.05], inertia=cylinder_inertia_z(0.35, 0.03, 0.10), tcp=0.13,
        shapes=[("capsule", trans(0, 0, 0.056), dict(radius=0.02, length=0.072)),
                ("capsule", trans(0, 0, 0.121), dict(radius=0.005, length=0.008))]),
    "jaw": dict(
        note="SYNTHETIC parallel-jaw gripper (not from robots.md): 0.9 kg, housing box 0.16 x 0.08 x 0.07 m, "
        "two fingers 0.015 x 0.02 x 0.08 m below it, modelled at their open position (30 mm apart, for parts up to 20 mm), closing "
        "along the TCP's x axis (the grasp frames' closing axis); TCP between the fingertips 0.15 m from the "
        "flange. The SimCell derives the detector's jaw model from these shapes.",
        mass=0.9, com=[0, 0, 0.045], inertia=box_inertia(0.9, 0.16, 0.08, 0.09), tcp=0.15,
        shapes=[("box", trans(0, 0, 0.035), dict(size=[0.16, 0.08, 0.07])),
                ("box", trans(0.0225, 0, 0.11), dict(size=[0.015, 0.02, 0.08])),
                ("box", trans(-0.0225, 0, 0.11), dict(size=[0.015, 0.02, 0.08]))]),
}


def tool_links(flange, tool_key, X_flange_tool=None):
    """Fixed gripper link + fixed TCP link (the deepest leaf, hence the default tip)."""
    t = TOOLS[tool_key]
    X = X_flange_tool or trans(0, 0, 0)
    s = f'  <joint name="{tool_key}_mount" type="fixed">\n    <parent link="{flange}"/>\n    <child link="{tool_key}_gripper"/>\n    {origin(X)}\n  </joint>\n'
    s += f'  <link name="{tool_key}_gripper">\n'
    s += inertia_xml(t["mass"], t["com"], t["inertia"], t["note"])
    for kind, T, dims in t["shapes"]:
        s += shape_xml(kind, T, **dims)
    s += '  </link>\n'
    s += f'  <joint name="{tool_key}_tcp_joint" type="fixed">\n    <parent link="{tool_key}_gripper"/>\n    <child link="tcp"/>\n    {origin(trans(0, 0, t["tcp"]))}\n  </joint>\n'
    s += '  <link name="tcp"/>\n'
    return s


def write(name, urdf_body, robot_name, header, yaml_text):
    path = os.path.join(HERE, name + ".urdf")
    with open(path, "w") as f:
        f.write('<?xml version="1.0"?>\n<!-- GENERATED by datasets/robots/make_robots.py; edit that script. -->\n')
        f.write(header)
        f.write(f'<robot name="{robot_name}">\n{urdf_body}</robot>\n')
    with open(os.path.join(HERE, name + ".limits.yaml"), "w") as f:
        f.write("# GENERATED by datasets/robots/make_robots.py; edit that script.\n" + yaml_text)


def joint_xml(name, jtype, parent, child, T, lower=None, upper=None, effort=None, velocity=None, axis=(0, 0, 1)):
    s = f'  <joint name="{name}" type="{jtype}">\n    <parent link="{parent}"/>\n    <child link="{child}"/>\n    {origin(T)}\n'
    if jtype != "fixed":
        s += f'    <axis xyz="{fmt(axis)}"/>\n'
        lim = f'effort="{effort!r}" velocity="{velocity!r}"'
        if lower is not None:
            lim = f'lower="{lower!r}" upper="{upper!r}" ' + lim
        s += f'    <limit {lim}/>\n'
    return s + '  </joint>\n'


# ================================ UR5e ================================
def ur5e(tool=None):
    # Standard DH, UR article "DH Parameters for calculations of kinematics and dynamics" (robots.md 2.3).
    d = [0.1625, 0, 0, 0.1333, 0.0997, 0.0996]
    a = [0, -0.425, -0.3922, 0, 0, 0]
    alpha = [PI / 2, 0, 0, PI / 2, -PI / 2, 0]
    # Masses and COMs in DH frame i, same article (robots.md 2.3).
    mass = [3.761, 8.058, 2.846, 1.37, 1.3, 0.365]
    com = [[0, -0.02561, 0.00193], [0.2125, 0, 0.11336], [0.15, 0.0, 0.0265], [0, -0.0018, 0.01634],
           [0, 0.0018, 0.01634], [0, 0, -0.001159]]
    # Principal moments about the COM: UR ROS2 description config/ur5e/physical_parameters.yaml (robots.md 2.3),
    # diagonal only (the small products are dropped), assigned to DH axes with the arm's long axis on x for the
    # upper arm and forearm (the ROS frames differ from DH frames; the long-axis moment is the small one).
    moments = [[0.00700210, 0.00648091, 0.00657286], [0.01505885, 0.33388086, 0.33247207],
               [0.00399632, 0.07879254, 0.07848510], [0.00165491, 0.00135962, 0.00126279],
               [0.00135617, 0.00127827, 0.00096614], [0.00018694, 0.00018908, 0.00025756]]
    names = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint",
             "wrist_3_joint"]
    links = ["base_link", "shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link",
             "wrist_3_link"]
    # Limits: ROS2 description config/ur5e/joint_limits.yaml (robots.md 2.3): +-360 deg (elbow +-180 deg),
    # 180 deg/s, effort 150 N m (J1-J3) / 28 N m (J4-J6).
    effort = [150, 150, 150, 28, 28, 28]
    body = '  <!-- base: UR ROS2 physical_parameters.yaml base_mass 4.0 kg ("might be incorrect"); the base is fixed, so it never enters the dynamics. -->\n'
    body += '  <link name="base_link">\n' + inertia_xml(4.0, [0, 0, 0.03], cylinder_inertia_z(4.0, 0.075, 0.06),
                                                        "base: mass from UR ROS2 description, inertia of a solid cylinder r 0.075 m x 0.06 m (assumed)")
    body += shape_xml("cylinder", trans(0, 0, 0.04), radius=0.075, length=0.08) + '  </link>\n'
    # Collision primitives (assumed, sized from the UR5e drawing class): per DH frame i.
    shapes_dh = [
        [("cylinder", trans(0, 0, 0), dict(radius=0.06, length=0.15))],
        [("capsule", matmul(trans(0.2125, 0, 0.135), [[0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1]]),
          dict(radius=0.055, length=0.425))],
        [("capsule", matmul(trans(0.196, 0, 0.02), [[0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1]]),
          dict(radius=0.045, length=0.392))],
        [("cylinder", trans(0, 0, 0), dict(radius=0.04, length=0.11))],
        [("cylinder", trans(0, 0, 0), dict(radius=0.04, length=0.11))],
        [("cylinder", trans(0, 0, -0.015), dict(radius=0.035, length=0.03))],
    ]
    X_prev = trans(0, 0, 0)  # joint 1 origin in base_link: base_link is DH frame 0
    for i in range(6):
        D = matmul(matmul(trans(0, 0, d[i]), trans(a[i], 0, 0)), rot_x(alpha[i]))  # DH frame i in link i
        lower, upper = (-PI, PI) if i == 2 else (-2 * PI, 2 * PI)
        body += joint_xml(names[i], "revolute", links[i], links[i + 1], X_prev, lower, upper, effort[i], PI)
        I_link = rotate_inertia(rot3(D), [[moments[i][0], 0, 0], [0, moments[i][1], 0], [0, 0, moments[i][2]]])
        body += f'  <link name="{links[i + 1]}">\n'
        body += inertia_xml(mass[i], apply(D, com[i]), I_link,
                            f"UR DH article mass/COM (DH frame {i + 1}, moved to this link frame); ROS2 physical_parameters.yaml moments")
        for kind, T, dims in shapes_dh[i]:
            body += shape_xml(kind, matmul(D, T), **dims)
        body += '  </link>\n'
        X_prev = D
    body += joint_xml("flange_joint", "fixed", "wrist_3_link", "tool0", X_prev)
    body += '  <!-- tool0 = DH frame 6 (the tool flange) -->\n  <link name="tool0"/>\n'
    name = "ur5e"
    if tool:
        body += tool_links("tool0", tool)
        name += "_" + tool
    # Acceleration: "not publicly available" (UR); the ROS2 joint_limits.yaml's 180 deg/s^2 is a planning
    # placeholder (robots.md 2.3). Used here: 6 rad/s^2, derived from this model's torque limits --
    # `hcm-bench-timing --headroom datasets/robots/ur5e_vacuum.urdf` finds >= 7.8 rad/s^2 for all joints
    # accelerating together with the worst signs, within 80 % of the effort left after gravity, over 5000
    # random configurations at rest; 6 leaves room for Coriolis terms and a payload. Jerk 60 rad/s^3 (the
    # same bench: >= 103 rad/s^3 within 80 % of the torque-rate limit). Torque rate: not published; 1000 N m/s
    # as the Panda's (ASSUMPTION). Armature: not published; 0.1 kg m^2 is the value lessons.md found
    # stabilising for discrete-time control (assumption).
    yaml = ("# UR5e joint limits beyond the URDF. Sources: robots.md 2.3 (UR ROS2 joint_limits.yaml).\n"
            "# acceleration 6 rad/s^2, jerk 60 rad/s^3: from this model's torque headroom (hcm-bench-timing\n"
            "# --headroom; UR publishes none). torque_rate, armature: NOT PUBLISHED -- assumptions (1000 N m/s as\n"
            "# the Panda; armature 0.1 kg m^2 per lessons.md).\njoints:\n")
    for n in names:
        yaml += f"  {n}: {{acceleration: 6.0, jerk: 60.0, torque_rate: 1000.0, armature: 0.1}}\n"
    yaml += ("# Closed-form IK parameters: UR standard DH (robots.md 2.3).\n"
             f"analytic_ik: {{type: ur6r, d1: {d[0]}, a2: {a[1]}, a3: {a[2]}, d4: {d[3]}, d5: {d[4]}, d6: {d[5]}}}\n")
    header = ("<!-- Universal Robots UR5e. Kinematics, masses and centres of mass: UR article 'DH Parameters for\n"
              "     calculations of kinematics and dynamics'; inertia moments: UR ROS2 description\n"
              "     physical_parameters.yaml; limits: UR ROS2 joint_limits.yaml (all as digested in\n"
              "     shared/reference/robots.md section 2.3). Collision primitives are assumed. -->\n")
    write(name, body, name, header, yaml)


# ================================ Panda ================================
def panda(tool=None):
    # Franka modified DH (Craig) from frankaemika/docs control_parameters (robots.md 2.1): row i = a_{i-1},
    # d_i, alpha_{i-1}; T_{i-1,i} = Rx(alpha) Tx(a) Rz(q) Tz(d).
    a = [0, 0, 0, 0.0825, -0.0825, 0, 0.088]
    d = [0.333, 0, 0.316, 0, 0.384, 0, 0]
    alpha = [0, -PI / 2, PI / 2, PI / 2, -PI / 2, PI / 2, PI / 2]
    # Panda joint limits (control-parameters-joint-panda.csv, robots.md 2.1).
    q_max = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973]
    q_min = [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973]
    qd_max = [2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100]
    qdd_max = [15, 7.5, 10, 12.5, 15, 20, 20]
    jerk_max = [7500, 3750, 5000, 6250, 7500, 10000, 10000]
    tau_max = [87, 87, 87, 87, 12, 12, 12]
    # Gaz et al. 2019 identified inertials (tables VIII/IX), MDH frame i, about the COM (robots.md 2.2);
    # link 1 COM z from MuJoCo Menagerie (-0.04762), as robots.md recommends.
    gaz = [
        (4.970684, [3.875e-3, 2.081e-3, -4.762e-2], [7.0337e-1, -1.3900e-4, 6.7720e-3, 7.0661e-1, 1.9169e-2, 9.1170e-3]),
        (0.646926, [-3.141e-3, -2.872e-2, 3.495e-3], [7.9620e-3, -3.9250e-3, 1.0254e-2, 2.8110e-2, 7.0400e-4, 2.5995e-2]),
        (3.228604, [2.7518e-2, 3.9252e-2, -6.6502e-2], [3.7242e-2, -4.7610e-3, -1.1396e-2, 3.6155e-2, -1.2805e-2, 1.0830e-2]),
        (3.587895, [-5.317e-2, 1.04419e-1, 2.7454e-2], [2.5853e-2, 7.7960e-3, -1.3320e-3, 1.9552e-2, 8.6410e-3, 2.8323e-2]),
        (1.225946, [-1.1953e-2, 4.1065e-2, -3.8437e-2], [3.5549e-2, -2.1170e-3, -4.0370e-3, 2.9474e-2, 2.2900e-4, 8.6270e-3]),
        (1.666555, [6.0149e-2, -1.4117e-2, -1.0517e-2], [1.9640e-3, 1.0900e-4, -1.1580e-3, 4.3540e-3, 3.4100e-4, 5.4330e-3]),
        (0.735522, [1.0517e-2, -4.252e-3, 6.1597e-2], [1.2516e-2, -4.2800e-4, -1.1960e-3, 1.0027e-2, -7.4100e-4, 4.8150e-3]),
    ]
    friction = [(0.54615, 5.1181, 0.039533), (0.87224, 9.0657, 0.025882), (0.64068, 10.136, -0.04607),
                (1.2794, 5.5903, 0.036194), (0.83904, 8.3469, 0.026226), (0.30301, 17.133, -0.021047),
                (0.56489, 10.336, 0.0035526)]
    # Collision primitives (assumed, sized like the MBM sphere model's link envelopes), per MDH link frame.
    shapes = [
        # link 1: the column below the shoulder, ending 9 cm under the joint-2 axis (link 2 covers the
        # shoulder housing): the upper arm (link 3) clears it over all of joint 2's range (+5 mm at +-1.76 rad),
        # as it does on the real arm (ending 5 cm under the axis, Franka's ready pose was in self-collision).
        [("cylinder", trans(0, 0, -0.17), dict(radius=0.07, length=0.16))],
        [("cylinder", trans(0, 0, 0), dict(radius=0.07, length=0.14))],
        [("cylinder", trans(0, 0, -0.12), dict(radius=0.065, length=0.18))],
        [("cylinder", trans(0, 0, 0), dict(radius=0.065, length=0.13))],
        [("capsule", trans(0, 0.06, -0.16), dict(radius=0.06, length=0.18))],
        [("cylinder", trans(0, 0, 0), dict(radius=0.055, length=0.1))],
        [("cylinder", trans(0, 0, 0.05), dict(radius=0.05, length=0.08))],
    ]
    body = '  <link name="panda_link0">\n'
    body += inertia_xml(2.9, [0, 0, 0.05], box_inertia(2.9, 0.2, 0.2, 0.15),
                        "base: fixed, never enters the dynamics (mass as in the MBM panda URDF; inertia assumed)")
    body += shape_xml("cylinder", trans(0, 0, 0.06), radius=0.09, length=0.12) + '  </link>\n'
    for i in range(7):
        T = matmul(matmul(rot_x(alpha[i]), trans(a[i], 0, 0)), trans(0, 0, d[i]))
        body += joint_xml(f"panda_joint{i + 1}", "revolute", f"panda_link{i}", f"panda_link{i + 1}", T,
                          q_min[i], q_max[i], tau_max[i], qd_max[i])
        m, c, v = gaz[i]
        I = [[v[0], v[1], v[2]], [v[1], v[3], v[4]], [v[2], v[4], v[5]]]
        body += f'  <link name="panda_link{i + 1}">\n' + inertia_xml(m, c, I, f"Gaz et al. 2019 link {i + 1} (robots.md 2.2)")
        for kind, X, dims in shapes[i]:
            body += shape_xml(kind, X, **dims)
        body += '  </link>\n'
    body += joint_xml("panda_joint8", "fixed", "panda_link7", "panda_link8", trans(0, 0, 0.107))
    body += '  <!-- panda_link8 = the flange, MDH "Flange" row d = 0.107 m (robots.md 2.1) -->\n  <link name="panda_link8"/>\n'
    name = "panda"
    if tool:
        # Franka's flange-to-hand rotation of -45 deg about z is kept for both tool variants.
        body += tool_links("panda_link8", tool, rot_z(-PI / 4))
        name += "_" + tool
    yaml = ("# Franka Panda limits beyond the URDF: q_ddot_max, jerk_max, tau_dot_max from Franka docs\n"
            "# control-parameters-joint-panda.csv (robots.md 2.1); friction: Gaz et al. 2019 sigmoid model\n"
            "# (robots.md 2.2). armature: NOT PUBLISHED -- 0.1 kg m^2 assumed (lessons.md: stabilises 1 kHz loops).\njoints:\n")
    for i in range(7):
        p1, p2, p3 = friction[i]
        yaml += (f"  panda_joint{i + 1}: {{acceleration: {qdd_max[i]}, jerk: {jerk_max[i]}, torque_rate: 1000.0, "
                 f"armature: 0.1, friction: {{phi1: {p1}, phi2: {p2}, phi3: {p3}}}}}\n")
    header = ("<!-- Franka Emika Panda. Kinematics: Franka modified DH; limits: Franka docs (robots.md 2.1);\n"
              "     inertials and friction: Gaz et al. 2019, RA-L 4(4) (robots.md 2.2). Collision primitives are assumed. -->\n")
    write(name, body, name, header, yaml)


# ================================ SCARA (synthetic) ================================
def scara(tool=None):
    # SYNTHETIC 4-axis SCARA, Epson LS6-60x class: arm lengths 0.325 m + 0.275 m and base height 0.1665 m as
    # in robots.md 2.5; everything else (masses, inertias, limits) is invented but physically consistent
    # (uniform solids).
    h, l1, l2 = 0.1665, 0.325, 0.275
    stroke = 0.2
    body = '  <!-- SYNTHETIC: not a vendor model. Link lengths from robots.md 2.5 (Epson LS6-60x class). -->\n'
    body += '  <link name="base_link">\n' + inertia_xml(12.0, [0, 0, 0.08], box_inertia(12.0, 0.2, 0.2, 0.16), "synthetic base") 
    body += shape_xml("box", trans(0, 0, 0.08), size=[0.2, 0.2, 0.16]) + '  </link>\n'
    # Arm 1: box along x from joint 1 to joint 2, 6 kg (synthetic).
    body += joint_xml("joint1", "revolute", "base_link", "arm1", trans(0, 0, h), -2.3, 2.3, 200.0, 7.0)
    body += '  <link name="arm1">\n' + inertia_xml(6.0, [l1 / 2, 0, 0.05], box_inertia(6.0, l1 + 0.1, 0.12, 0.1), "synthetic: uniform box 6 kg")
    body += shape_xml("box", trans(l1 / 2, 0, 0.05), size=[l1 + 0.12, 0.12, 0.1]) + '  </link>\n'
    # Arm 2: box 4 kg including the J3/J4 drives (synthetic).
    body += joint_xml("joint2", "revolute", "arm1", "arm2", trans(l1, 0, 0.1), -2.6, 2.6, 100.0, 11.0)
    body += '  <link name="arm2">\n' + inertia_xml(4.0, [l2 / 2, 0, 0.05], box_inertia(4.0, l2 + 0.1, 0.1, 0.1), "synthetic: uniform box 4 kg")
    body += shape_xml("box", trans(l2 / 2, 0, 0.05), size=[l2 + 0.1, 0.1, 0.1]) + '  </link>\n'
    # Joint 3: ball-screw quill moving down (axis -z), stroke 0.2 m; quill 0.8 kg rod r 0.01 m x 0.35 m.
    body += joint_xml("joint3", "prismatic", "arm2", "quill", trans(l2, 0, 0.0), 0.0, stroke, 300.0, 1.1, axis=(0, 0, -1))
    body += '  <link name="quill">\n' + inertia_xml(0.8, [0, 0, 0.1], cylinder_inertia_z(0.8, 0.01, 0.35), "synthetic: rod 0.8 kg")
    body += shape_xml("capsule", trans(0, 0, 0.1), radius=0.012, length=0.3) + '  </link>\n'
    body += joint_xml("joint4", "revolute", "quill", "flange_link", trans(0, 0, -0.08), -2 * PI, 2 * PI, 12.0, 40.0)
    body += '  <link name="flange_link">\n' + inertia_xml(0.2, [0, 0, -0.01], cylinder_inertia_z(0.2, 0.03, 0.02), "synthetic: disc 0.2 kg")
    body += shape_xml("cylinder", trans(0, 0, -0.01), radius=0.03, length=0.02) + '  </link>\n'
    # Flange frame: z pointing down (tools hang from it).
    body += joint_xml("flange_joint", "fixed", "flange_link", "flange", matmul(trans(0, 0, -0.02), rot_x(PI)))
    body += '  <link name="flange"/>\n'
    name = "scara"
    if tool:
        body += tool_links("flange", tool)
        name += "_" + tool
    yaml = ("# SYNTHETIC SCARA limits (not vendor data); armature: synthetic reflected rotor inertias.\njoints:\n"
            "  joint1: {acceleration: 30.0, jerk: 3000.0, torque_rate: 2000.0, armature: 0.2}\n"
            "  joint2: {acceleration: 40.0, jerk: 4000.0, torque_rate: 2000.0, armature: 0.1}\n"
            "  joint3: {acceleration: 10.0, jerk: 1000.0, torque_rate: 5000.0, armature: 0.5}\n"
            "  joint4: {acceleration: 100.0, jerk: 10000.0, torque_rate: 500.0, armature: 0.005}\n"
            f"analytic_ik: {{type: scara, a1: {l1}, a2: {l2}}}\n")
    header = "<!-- SYNTHETIC 4-axis SCARA (Epson LS6-class link lengths, robots.md 2.5); all dynamics invented. -->\n"
    write(name, body, name, header, yaml)


if __name__ == "__main__":
    for tool in (None, "vacuum", "jaw"):
        ur5e(tool)
        panda(tool)
        scara(tool)
    print("wrote", sorted(f for f in os.listdir(HERE) if f.endswith((".urdf", ".yaml"))))
