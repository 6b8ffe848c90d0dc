"""The C of ``<name>_integrate``: q moved by qdot for h seconds (docs/abi.md).

Generated per controller from the problem's configuration blocks (how q and qdot line up
joint by joint): 1-dof coordinates ``q + h qdot``; a quaternion (ball joint, free base) by
the exponential map of its angular velocity in the rotated frame, normalised; a free
joint's position by its linear velocity; a diff-drive (unicycle) base along the arc;
locked joints unchanged. The same rules as ``runtime.Controller.integrate`` (a test runs
both, and MuJoCo's ``mj_integratePos``, on the same inputs).
"""

from __future__ import annotations

_QUAT_STEP = """
/* quat (x) exp(omega h / 2), omega in the rotated frame, normalised; out may be in */
static void @P@quat_step(const double *in, const double *omega, double h, double *out) {
    const double n = sqrt(omega[0] * omega[0] + omega[1] * omega[1] + omega[2] * omega[2]);
    const double half = 0.5 * n * h;
    const double k = half > 1e-12 ? sin(half) / n : 0.5 * h;
    const double dw = cos(half), dx = k * omega[0], dy = k * omega[1], dz = k * omega[2];
    const double w = in[0], x = in[1], y = in[2], z = in[3];
    double r[4], s;
    int i;
    r[0] = w * dw - x * dx - y * dy - z * dz;
    r[1] = w * dx + x * dw + y * dz - z * dy;
    r[2] = w * dy - x * dz + y * dw + z * dx;
    r[3] = w * dz + x * dy - y * dx + z * dw;
    s = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3]);
    for (i = 0; i < 4; ++i) out[i] = s > 0.0 ? r[i] / s : (i == 0 ? 1.0 : 0.0);
}
"""


def integrate_function(P: str, U: str, blocks: tuple[dict, ...]) -> str:
    """C definition of ``<name>_integrate`` (P: the symbol prefix ``name_``, U: the macro
    prefix ``NAME``); blocks empty: q and qdot entry by entry."""
    body = []
    kinds = {b["kind"] for b in blocks}
    for b in blocks:
        i, v, n = int(b["q"]), int(b["v"]), int(b["nq"])
        if v < 0:
            body.append(f"    /* {b['joint']}: locked */")
            body += [f"    q_next[{i + k}] = q[{i + k}];" for k in range(n)]
        elif b["kind"] == "ball":
            body.append(f"    {P}quat_step(q + {i}, qdot + {v}, h, q_next + {i});"
                        f"  /* {b['joint']} */")
        elif b["kind"] == "free":
            body.append(f"    /* {b['joint']}: position, then orientation */")
            body += [f"    q_next[{i + k}] = q[{i + k}] + h * qdot[{v + k}];" for k in range(3)]
            body.append(f"    {P}quat_step(q + {i + 3}, qdot + {v + 3}, h, q_next + {i + 3});")
        elif b["kind"] == "unicycle":
            body.append(f"    {{ /* {b['joint']}: along the arc of (speed, yaw rate) */")
            body.append(f"        const double v = qdot[{v}], r = qdot[{v + 1}], "
                        f"yaw = q[{i + 2}];")
            body.append("        if (fabs(r * h) > 1e-9) {")
            body.append(f"            q_next[{i}] = q[{i}] + v / r * (sin(yaw + r * h) - "
                        "sin(yaw));")
            body.append(f"            q_next[{i + 1}] = q[{i + 1}] - v / r * (cos(yaw + r * h) - "
                        "cos(yaw));")
            body.append("        } else {")
            body.append(f"            q_next[{i}] = q[{i}] + v * h * cos(yaw + 0.5 * r * h);")
            body.append(f"            q_next[{i + 1}] = q[{i + 1}] + v * h * "
                        "sin(yaw + 0.5 * r * h);")
            body.append("        }")
            body.append(f"        q_next[{i + 2}] = yaw + r * h;")
            body.append("    }")
        else:
            body += [f"    q_next[{i + k}] = q[{i + k}] + h * qdot[{v + k}];" for k in range(n)]
    if not blocks:
        body = [f"    for (i = 0; i < {U}_NQ; ++i) q_next[i] = q[i] + h * qdot[i];"]
    helper = _QUAT_STEP.replace("@P@", P) if kinds & {"ball", "free"} else ""
    decl = "    int i;\n" if not blocks else ""
    return (helper + f"""
int {P}integrate(const double *q, const double *qdot, double h, double *q_next) {{
{decl}    if (!q || !qdot || !q_next || !isfinite(h) || !{P}all_finite(q, {U}_NQ) ||
        !{P}all_finite(qdot, {U}_NV))
        return {U}_REJECTED_INPUT;
""" + "\n".join(body) + f"\n    return {U}_OK;\n}}\n")
