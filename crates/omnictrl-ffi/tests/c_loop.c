/* The paper's scenario for 20 s through the C interface, with a plant
 * integrated here (explicit Euler at 0.1 ms under a 1 ms controller):
 * checks the header against the library, that the loop stays inside its
 * constraint set and tracks, that a NaN measurement gives zero torque, and
 * that a bad parameter is reported with its field. Then the same scenario on
 * four wheels, with a plant of any wheel layout derived here from the wheels
 * (M V' = n J^T tau - c J^T J V + m w (vy, -vx, 0), M = diag(m, m, Iv) +
 * Iw J^T J): the omni4 preset with the optimal allocation and a custom
 * mecanum rectangle with the clip allocation, both under uneven torque
 * limits tight enough to saturate. Every step's torques must be finite,
 * within the limits (at a limit where flagged saturated), zero past the
 * wheel count, and the demand met while nothing saturates; the loops must
 * stay inside the constraint set and track. Bad geometry (a zero radius) and
 * a wheel count that does not fit the robot must be refused with messages
 * naming the field. Exit status 0 on success. */
#include "omnictrl.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

_Static_assert(sizeof(omnictrl_controller) == OMNICTRL_CONTROLLER_BYTES, "controller storage");
_Static_assert(sizeof(omnictrl_state) == OMNICTRL_STATE_BYTES, "state storage");
_Static_assert((OMNICTRL_SATURATED_ALL & (OMNICTRL_CONSTRAINT_OK | OMNICTRL_CLIPPED | OMNICTRL_INPUT_OK |
                                         OMNICTRL_FINITE_OK)) == 0,
               "saturation bits clear of the other flags");

static int fail(const char *what) {
    fprintf(stderr, "FAILED: %s\n", what);
    return 1;
}

/* The paper's robot's mass, inertias, friction and gear. */
static const double M_ = 9, IV = 11, IW = 0.05, C_ = 0.02, N_ = 1;

static void reference(double t, double qr[3], double dqr[3]) {
    qr[0] = 1.5 * sin(0.1 * t); qr[1] = sin(0.2 * t); qr[2] = sin(0.1 * t);
    dqr[0] = 0.15 * cos(0.1 * t); dqr[1] = 0.2 * cos(0.2 * t); dqr[2] = 0.1 * cos(0.1 * t);
}

/* Inverse of a 3 x 3 matrix (cofactors; the mass matrix is well conditioned). */
static void inverse3(const double a[3][3], double out[3][3]) {
    const double d = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
                     a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                     a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            const int r0 = (j + 1) % 3, r1 = (j + 2) % 3, c0 = (i + 1) % 3, c1 = (i + 2) % 3;
            out[i][j] = (a[r0][c0] * a[r1][c1] - a[r0][c1] * a[r1][c0]) / d;
        }
}

/* Closed loop of 20 s on the robot of `p` (wheels in `w`, n of them) with the
 * plant derived from the same wheels. Returns NULL or what failed; the
 * largest |q - q_r| over the last 5 s and the number of steps with a
 * saturated wheel in *err_last, *saturated_steps. */
static const char *wheeled_loop(const omnictrl_params *p, const omnictrl_wheel *w, int n, double *err_last,
                                int *saturated_steps) {
    static omnictrl_controller ctrl;
    static omnictrl_state state;
    char msg[256];
    if (omnictrl_controller_init(&ctrl, p, msg, sizeof msg) != 0) {
        fprintf(stderr, "%s\n", msg);
        return "init";
    }
    double J[OMNICTRL_MAX_WHEELS][3], Mi[3][3], G[3][3] = {{0}};
    for (int i = 0; i < n; ++i) {
        const double norm = hypot(w[i].direction[0], w[i].direction[1]);
        const double dx = w[i].direction[0] / norm, dy = w[i].direction[1] / norm;
        const double tg = tan(w[i].roller_angle_deg * acos(-1.0) / 180);
        const double ex = dx - tg * dy, ey = dy + tg * dx, px = w[i].position[0], py = w[i].position[1];
        J[i][0] = ex / w[i].radius; J[i][1] = ey / w[i].radius; J[i][2] = (px * ey - py * ex) / w[i].radius;
    }
    for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b)
            for (int i = 0; i < n; ++i) G[a][b] += J[i][a] * J[i][b];
    double Mm[3][3];
    for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) Mm[a][b] = IW * G[a][b] + (a != b ? 0 : a < 2 ? M_ : IV);
    inverse3(Mm, Mi);

    double q[3] = {0.4, -0.4, 0.3}, v[3] = {0.1, 0.1, 0.1}, qr[3], dqr[3];
    const double dt = 1e-3;
    omnictrl_output out;
    *err_last = 0;
    *saturated_steps = 0;
    for (int k = 0; k < 20000; ++k) {
        const double t = k * dt;
        reference(t, qr, dqr);
        if (k == 0) omnictrl_state_init(&ctrl, &state, q, v, qr, dqr);
        const uint32_t f = omnictrl_step(&ctrl, &state, t, q, v, qr, dqr, dt, &out);
        if (!(f & OMNICTRL_INPUT_OK) || !(f & OMNICTRL_FINITE_OK)) return "inputs or law not finite";
        if (!(f & OMNICTRL_CONSTRAINT_OK)) return "left the constraint set";
        if ((int)out.n_wheels != n) return "wheel count";
        if (f & OMNICTRL_SATURATED_ALL & ~((uint32_t)OMNICTRL_SATURATED_1 * ((1u << n) - 1)))
            return "saturation bit past the wheel count";
        if (f & OMNICTRL_SATURATED_ALL) ++*saturated_steps;
        for (int i = 0; i < OMNICTRL_MAX_WHEELS; ++i) {
            const double u = out.tau[i];
            if (!isfinite(u) || !isfinite(out.tau_cmd[i])) return "torque not finite";
            if (i >= n) {
                if (u != 0) return "torque past the wheel count";
                continue;
            }
            if (u < p->tau_min[i] || u > p->tau_max[i]) return "torque beyond its limits";
            if ((f & (OMNICTRL_SATURATED_1 << i)) && u != p->tau_min[i] && u != p->tau_max[i])
                return "saturated wheel not at a limit";
        }
        for (int i = 0; i < 3; ++i) {
            if (!isfinite(out.unmet[i])) return "unmet demand not finite";
            if (!(f & OMNICTRL_SATURATED_ALL) && fabs(out.unmet[i]) > 1e-9) return "demand unmet, nothing saturated";
        }
        for (int j = 0; j < 10; ++j) {
            const double h = dt / 10, th = q[2];
            double force[3] = {M_ * v[2] * v[1], -M_ * v[2] * v[0], 0}; /* n J^T tau - c J^T J V + m w (vy, -vx, 0) */
            for (int a = 0; a < 3; ++a) {
                for (int i = 0; i < n; ++i) force[a] += N_ * J[i][a] * out.tau[i];
                for (int b = 0; b < 3; ++b) force[a] -= C_ * G[a][b] * v[b];
            }
            double dv[3];
            for (int a = 0; a < 3; ++a) dv[a] = Mi[a][0] * force[0] + Mi[a][1] * force[1] + Mi[a][2] * force[2];
            q[0] += h * (cos(th) * v[0] - sin(th) * v[1]);
            q[1] += h * (sin(th) * v[0] + cos(th) * v[1]);
            q[2] += h * v[2];
            for (int i = 0; i < 3; ++i) v[i] += h * dv[i];
        }
        if (t > 15) {
            for (int i = 0; i < 3; ++i) *err_last = fmax(*err_last, fabs(q[i] - qr[i]));
        }
    }
    return NULL;
}

/* Uneven limits, tight enough that the first tenths of a second saturate. */
static void tight_limits(omnictrl_params *p) {
    for (int i = 0; i < OMNICTRL_MAX_WHEELS; ++i) {
        p->tau_min[i] = -1.2 - 0.1 * i;
        p->tau_max[i] = 1.5 + 0.1 * i;
    }
}

static int four_wheels(void) {
    const double L = 0.4, r = 0.05, pi = acos(-1.0);
    omnictrl_params p;
    double err_last;
    int sat;

    /* The omni4 preset, optimal allocation. */
    omnictrl_params_paper(&p);
    p.robot = OMNICTRL_ROBOT_OMNI4;
    p.n_wheels = 4;
    p.allocation = OMNICTRL_ALLOCATION_OPTIMAL;
    tight_limits(&p);
    omnictrl_wheel omni4[4];
    for (int i = 0; i < 4; ++i) {
        const double a = (45 + 90 * i) * pi / 180;
        omni4[i] = (omnictrl_wheel){{L * cos(a), L * sin(a)}, {-sin(a), cos(a)}, r, 0};
    }
    const char *why = wheeled_loop(&p, omni4, 4, &err_last, &sat);
    if (why) return fail(why);
    if (!(sat > 0)) return fail("omni4: the limits never saturated");
    if (!(err_last < 0.1)) return fail("omni4: tracking error over the last 5 s");
    printf("c_loop: omni4 (optimal): max |q - q_r| over the last 5 s = %.4f; %d steps with a saturated wheel\n",
           err_last, sat);

    /* A custom mecanum rectangle (0.5 m by 0.36 m, rollers forming an X), clip allocation. */
    omnictrl_params_paper(&p);
    p.robot = OMNICTRL_ROBOT_CUSTOM;
    p.n_wheels = 4;
    tight_limits(&p);
    const double lx = 0.25, ly = 0.18;
    const omnictrl_wheel rect[4] = {
        {{lx, ly}, {1, 0}, 0.04, -45},
        {{lx, -ly}, {1, 0}, 0.04, 45},
        {{-lx, ly}, {1, 0}, 0.04, 45},
        {{-lx, -ly}, {1, 0}, 0.04, -45},
    };
    memcpy(p.wheels, rect, sizeof rect);
    why = wheeled_loop(&p, rect, 4, &err_last, &sat);
    if (why) return fail(why);
    if (!(sat > 0)) return fail("custom: the limits never saturated");
    if (!(err_last < 0.1)) return fail("custom: tracking error over the last 5 s");
    printf("c_loop: custom mecanum (clip): max |q - q_r| over the last 5 s = %.4f; %d steps with a saturated wheel\n",
           err_last, sat);

    /* Bad geometry and a count that does not fit are refused with their field. */
    static omnictrl_controller ctrl;
    char err[256];
    p.wheels[1].radius = 0;
    if (omnictrl_controller_init(&ctrl, &p, err, sizeof err) != 1) return fail("zero radius accepted");
    if (strncmp(err, "robot.wheels.radius[1] = 0", 26) != 0) return fail(err);
    p.wheels[1].radius = 0.04;
    p.n_wheels = 2;
    if (omnictrl_controller_init(&ctrl, &p, err, sizeof err) != 1) return fail("two wheels accepted");
    if (strncmp(err, "robot.n_wheels = 2", 18) != 0) return fail(err);
    omnictrl_params_paper(&p);
    p.robot = OMNICTRL_ROBOT_MECANUM4;
    if (omnictrl_controller_init(&ctrl, &p, err, sizeof err) != 1) return fail("mecanum4 on 3 wheels accepted");
    if (strncmp(err, "robot.n_wheels = 3", 18) != 0) return fail(err);
    printf("c_loop: four-wheeled loops, torque limits and bad-geometry checks passed\n");
    return 0;
}

int main(void) {
    omnictrl_params p;
    omnictrl_params_paper(&p);
    static omnictrl_controller ctrl;
    static omnictrl_state state;
    char err[256];
    if (omnictrl_controller_init(&ctrl, &p, err, sizeof err) != 0) return fail(err);

    /* Plant coefficients of the corrected model (paper eq. 5). */
    const double m = 9, L = 0.4, r = 0.05, Iv = 11, Iw = 0.05, c = 0.02, n = 1;
    const double D1 = 3 * Iw + 2 * m * r * r, D2 = 3 * Iw * L * L + Iv * r * r;
    const double a1 = -3 * c / D1, a2 = 2 * m * r * r / D1, a3 = -3 * c * L * L / D2;
    const double b1 = n * r / D1, b2 = n * r * L / D2, s3 = sqrt(3.0);

    double q[3] = {0.4, -0.4, 0.3}, v[3] = {0.1, 0.1, 0.1};
    const double dt = 1e-3;
    double qr[3], dqr[3];
    omnictrl_output out;
    double err_last = 0;
    for (int k = 0; k < 20000; ++k) {
        const double t = k * dt;
        qr[0] = 1.5 * sin(0.1 * t); qr[1] = sin(0.2 * t); qr[2] = sin(0.1 * t);
        dqr[0] = 0.15 * cos(0.1 * t); dqr[1] = 0.2 * cos(0.2 * t); dqr[2] = 0.1 * cos(0.1 * t);
        if (k == 0) omnictrl_state_init(&ctrl, &state, q, v, qr, dqr);
        uint32_t f = omnictrl_step(&ctrl, &state, t, q, v, qr, dqr, dt, &out);
        if (!(f & OMNICTRL_CONSTRAINT_OK) || !(f & OMNICTRL_INPUT_OK)) return fail("left the constraint set");
        for (int j = 0; j < 10; ++j) {
            const double h = dt / 10, *u = out.tau, th = q[2];
            double dv[3] = {
                a1 * v[0] + a2 * v[2] * v[1] + b1 * (-u[0] - u[1] + 2 * u[2]),
                a1 * v[1] - a2 * v[2] * v[0] + s3 * b1 * (u[0] - u[1]),
                a3 * v[2] + b2 * (u[0] + u[1] + u[2]),
            };
            q[0] += h * (cos(th) * v[0] - sin(th) * v[1]);
            q[1] += h * (sin(th) * v[0] + cos(th) * v[1]);
            q[2] += h * v[2];
            for (int i = 0; i < 3; ++i) v[i] += h * dv[i];
        }
        if (t > 15) {
            for (int i = 0; i < 3; ++i) err_last = fmax(err_last, fabs(q[i] - qr[i]));
        }
    }
    if (!(err_last < 0.1)) return fail("tracking error over the last 5 s");

    double bad[3] = {NAN, 0, 0};
    uint32_t f = omnictrl_step(&ctrl, &state, 20.0, bad, v, qr, dqr, dt, &out);
    if ((f & OMNICTRL_INPUT_OK) || out.tau[0] != 0 || out.tau[1] != 0 || out.tau[2] != 0)
        return fail("NaN measurement");

    p.b1[1] = 0;
    if (omnictrl_controller_init(&ctrl, &p, err, sizeof err) != 1) return fail("zero bound accepted");
    if (strncmp(err, "controller.b1[1] = 0", 20) != 0) return fail(err);
    printf("c_loop: kiwi: max |q - q_r| over the last 5 s = %.4f; NaN and bad-parameter checks passed\n", err_last);
    if (out.n_wheels != 3) return fail("kiwi: wheel count");
    return four_wheels();
}
