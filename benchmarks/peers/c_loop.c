/*
 * The paper's closed loop written in C, as a user would write it: the same
 * loop as the Numba peer (peers/numba_loop.py), statement for statement.
 *
 * One function, omni_loop, holds the whole sampled-data loop: the state in
 * small arrays on the stack, a loop over the controller periods, and every
 * row written into a caller-owned (n_steps + 1) x OMNI_COLUMNS array of
 * doubles with the native core's columns (the order of
 * omnictrl._core.columns()). Per period the controller reads q_k, V_k and
 * the reference at t_k, computes the torque (eqs. 11, 12, 16, 18, 24, 25,
 * 34, 9), records the row and advances its own states by forward Euler
 * (eqs. 10, 24, 35); the plant (eqs. 1, 5, 8) is integrated over the period
 * by classical RK4 with the saturated torque (6) held and the disturbance
 * evaluated at the stage times. The maths library is the system's (sin,
 * cos, exp, sqrt as the equations are written).
 *
 * Built by benchmarks/peers/c_loop.py with the system compiler,
 * cc -O3 -march=native, into a shared library called through ctypes.
 */
#include <math.h>

/* Columns of a row (peers/numba_loop.py's COLUMNS). */
#define OMNI_COLUMNS 66
/* Most RBF nodes the loop holds (its arrays are on the stack). */
#define OMNI_MAX_NODES 64

/* Every number of the loop; the fields of peers/params.py's LoopParams but
 * the centres and the counts, which omni_loop takes as arguments. */
typedef struct {
    double a1, a2, a3;
    double B[3][3], B_model[3][3], B_inv[3][3];
    double k1[3], k2[3], b1[3], b2[3], L1[3], L2[3];
    double r1, r2, rho, rho_w, width;
    double tau_min[3], tau_max[3];
    double clip;
    double ref_amp[3], ref_omega[3], ref_phase[3], ref_offset[3];
    double dist_amp[3], dist_omega[3], dist_phase[3], dist_bias[3];
    double q0[3], V0[3], beta10[3], beta20[3];
    double dt;
} omni_params;

static double clamp(double x, double lo, double hi) { return fmin(fmax(x, lo), hi); }

/* Runs the loop; fills log (n_steps + 1 rows). Returns 0, or -1 when
 * n_nodes is out of 1..OMNI_MAX_NODES or substeps < 1. */
int omni_loop(const omni_params *p, const double *centres, long n_nodes, long substeps, long n_steps,
              double *log)
{
    if (n_nodes < 1 || n_nodes > OMNI_MAX_NODES || substeps < 1)
        return -1;
    double x[6], beta1[3], beta2[3], xi1[3] = {0}, xi2[3] = {0};
    double W[3][OMNI_MAX_NODES] = {{0}};
    double qr[3], qr_dot[3], e1[3], e2[3], lam1[3], lam2[3], cos2_e2[3], h1[3], h2[3];
    double alpha[3], xi1_dot[3], xi2_dot[3], phi[OMNI_MAX_NODES], nn[3], u[3];
    double tau_cmd[3], tau[3], dtau[3], beta1_dot[3], beta2_dot[3], w[3], k[4][6], xs[6];
    const double h = p->dt / (double)substeps;
    for (int i = 0; i < 3; i++) {
        x[i] = p->q0[i];
        x[3 + i] = p->V0[i];
        beta1[i] = p->beta10[i];
        beta2[i] = p->beta20[i];
    }
    for (long step = 0; step <= n_steps; step++) {
        const double t = (double)step * p->dt;
        /* reference and its analytic derivative */
        for (int i = 0; i < 3; i++) {
            const double arg = p->ref_omega[i] * t + p->ref_phase[i];
            qr[i] = p->ref_amp[i] * sin(arg) + p->ref_offset[i];
            qr_dot[i] = p->ref_amp[i] * p->ref_omega[i] * cos(arg);
        }
        const double c = cos(x[2]), s = sin(x[2]);
        /* (11), (16), (18): position error, barrier terms, virtual control */
        for (int i = 0; i < 3; i++) {
            e1[i] = x[i] - qr[i] - beta1[i];
            const double lim = (1.0 - p->clip) * p->b1[i];
            const double eb = clamp(e1[i], -lim, lim);
            const double v = M_PI * eb * eb / (p->b1[i] * p->b1[i]);
            const double cv = cos(0.5 * v);
            lam1[i] = eb / (cv * cv);
            h1[i] = 0.5 * eb * (fabs(v) < 1e-8 ? 1.0 : sin(v) / v);
            w[i] = -p->k1[i] * h1[i] + qr_dot[i] - p->L1[i] * beta1[i];
        }
        if (step == 0) { /* xi1(0) = alpha(0): the differentiator starts without a transient */
            xi1[0] = c * w[0] + s * w[1];
            xi1[1] = -s * w[0] + c * w[1];
            xi1[2] = w[2];
        }
        alpha[0] = c * w[0] + s * w[1]; /* S^T w */
        alpha[1] = -s * w[0] + c * w[1];
        alpha[2] = w[2];
        /* (12), (16), (24): velocity error, its barrier terms, Levant differentiator */
        for (int i = 0; i < 3; i++) {
            e2[i] = x[3 + i] - alpha[i] - beta2[i];
            const double lim = (1.0 - p->clip) * p->b2[i];
            const double eb = clamp(e2[i], -lim, lim);
            const double v = M_PI * eb * eb / (p->b2[i] * p->b2[i]);
            const double cv = cos(0.5 * v);
            cos2_e2[i] = cv * cv;
            lam2[i] = eb / (cv * cv);
            h2[i] = 0.5 * eb * (fabs(v) < 1e-8 ? 1.0 : sin(v) / v);
            const double dev = xi1[i] - alpha[i];
            const double sgn = dev > 0.0 ? 1.0 : (dev < 0.0 ? -1.0 : 0.0);
            xi1_dot[i] = -p->r1 * sqrt(fabs(dev)) * sgn + xi2[i];
            xi2_dot[i] = -p->r2 * sgn;
        }
        /* (9): RBF network on V */
        for (long j = 0; j < n_nodes; j++) {
            double d2 = 0.0;
            for (int i = 0; i < 3; i++) {
                const double dv = x[3 + i] - centres[3 * j + i];
                d2 += dv * dv;
            }
            phi[j] = exp(-d2 / (p->width * p->width));
        }
        for (int i = 0; i < 3; i++) {
            double acc = 0.0;
            for (long j = 0; j < n_nodes; j++)
                acc += W[i][j] * phi[j];
            nn[i] = acc;
        }
        /* (25), (34): torque, with the non-singular cross term cos^2(.) S^T lambda1 */
        const double st_lam1[3] = {c * lam1[0] + s * lam1[1], -s * lam1[0] + c * lam1[1], lam1[2]};
        for (int i = 0; i < 3; i++) {
            const double cross = cos2_e2[i] * st_lam1[i];
            u[i] = -p->k2[i] * h2[i] - cross - p->L2[i] * beta2[i] - nn[i] + xi1_dot[i] - 1.5 * lam2[i];
        }
        for (int i = 0; i < 3; i++) {
            tau_cmd[i] = p->B_inv[i][0] * u[0] + p->B_inv[i][1] * u[1] + p->B_inv[i][2] * u[2];
            tau[i] = clamp(tau_cmd[i], p->tau_min[i], p->tau_max[i]); /* (6) */
            dtau[i] = tau_cmd[i] - tau[i];                            /* (7) */
        }
        /* the row of t_k */
        double *row = log + step * OMNI_COLUMNS;
        row[0] = t;
        int ok_c = 1, ok_i = 1;
        for (int i = 0; i < 3; i++) {
            row[1 + i] = x[i];
            row[4 + i] = x[3 + i];
            row[7 + i] = qr[i];
            row[10 + i] = qr_dot[i];
            row[16 + i] = e1[i];
            row[19 + i] = e2[i];
            row[22 + i] = alpha[i];
            row[25 + i] = xi1_dot[i];
            row[28 + i] = lam1[i];
            row[31 + i] = lam2[i];
            row[34 + i] = nn[i];
            row[37 + i] = beta1[i];
            row[40 + i] = beta2[i];
            const double m1 = p->b1[i] - fabs(e1[i]);
            const double m2 = p->b2[i] - fabs(e2[i]);
            row[43 + i] = m1;
            row[46 + i] = m2;
            ok_c = ok_c && m1 > 0.0 && m2 > 0.0;
            ok_i = ok_i && isfinite(x[i]) && isfinite(x[3 + i]);
            row[49 + i] = tau_cmd[i];
            row[52 + i] = tau[i];
            row[55 + i] = (tau_cmd[i] > p->tau_max[i] || tau_cmd[i] < p->tau_min[i]) ? 1.0 : 0.0;
            row[58 + i] = p->dist_amp[i] * sin(p->dist_omega[i] * t + p->dist_phase[i]) + p->dist_bias[i];
            /* the demand the torque leaves unmet, u - B sat(tau) (model's B) */
            row[63 + i] = u[i] - (p->B_model[i][0] * tau[0] + p->B_model[i][1] * tau[1] + p->B_model[i][2] * tau[2]);
        }
        row[13] = c * qr_dot[0] + s * qr_dot[1]; /* vr = S^T q_r' */
        row[14] = -s * qr_dot[0] + c * qr_dot[1];
        row[15] = qr_dot[2];
        row[61] = ok_c ? 1.0 : 0.0;
        row[62] = ok_i ? 1.0 : 0.0;
        if (step == n_steps)
            break;
        /* (10), (24), (35): forward Euler of the controller's states */
        for (int i = 0; i < 3; i++)
            beta2_dot[i] = -p->L2[i] * beta2[i]
                           + (p->B_model[i][0] * dtau[0] + p->B_model[i][1] * dtau[1] + p->B_model[i][2] * dtau[2]);
        beta1_dot[0] = -p->L1[0] * beta1[0] + c * beta2[0] - s * beta2[1];
        beta1_dot[1] = -p->L1[1] * beta1[1] + s * beta2[0] + c * beta2[1];
        beta1_dot[2] = -p->L1[2] * beta1[2] + beta2[2];
        for (int i = 0; i < 3; i++) {
            beta1[i] += p->dt * beta1_dot[i];
            beta2[i] += p->dt * beta2_dot[i];
            xi1[i] += p->dt * xi1_dot[i];
            xi2[i] += p->dt * xi2_dot[i];
            for (long j = 0; j < n_nodes; j++)
                W[i][j] += p->dt * p->rho * (lam2[i] * phi[j] - p->rho_w * W[i][j]);
        }
        /* (1), (5), (8): RK4 of the plant with sat(tau) held */
        double bt[3];
        for (int i = 0; i < 3; i++)
            bt[i] = p->B[i][0] * tau[0] + p->B[i][1] * tau[1] + p->B[i][2] * tau[2];
        for (long sub = 0; sub < substeps; sub++) {
            const double t0 = t + (double)sub * h;
            for (int stage = 0; stage < 4; stage++) {
                const double ts = stage == 0 ? t0 : (stage == 3 ? t0 + h : t0 + 0.5 * h);
                const double frac = stage == 0 ? 0.0 : (stage == 3 ? h : 0.5 * h);
                for (int j = 0; j < 6; j++)
                    xs[j] = stage == 0 ? x[j] : x[j] + frac * k[stage - 1][j];
                const double cs = cos(xs[2]), sn = sin(xs[2]);
                const double vx = xs[3], vy = xs[4], om = xs[5];
                double d[3];
                for (int i = 0; i < 3; i++)
                    d[i] = p->dist_amp[i] * sin(p->dist_omega[i] * ts + p->dist_phase[i]) + p->dist_bias[i];
                k[stage][0] = cs * vx - sn * vy;
                k[stage][1] = sn * vx + cs * vy;
                k[stage][2] = om;
                k[stage][3] = p->a1 * vx + p->a2 * om * vy + bt[0] + d[0];
                k[stage][4] = p->a1 * vy - p->a2 * om * vx + bt[1] + d[1];
                k[stage][5] = p->a3 * om + bt[2] + d[2];
            }
            for (int j = 0; j < 6; j++)
                x[j] += h / 6.0 * (k[0][j] + 2.0 * k[1][j] + 2.0 * k[2][j] + k[3][j]);
        }
    }
    return 0;
}
