/* The cooperative-transport world's substep (world.py: TransportSim._substep and _contact), in C.
 *
 * A transcription of the pure-Python reference, operation for operation: every
 * expression keeps the reference's operands and evaluation order (C and
 * Python both associate + - * / left to right), the only functions are
 * sqrt, sin, cos and fabs from libm, and the file is compiled without
 * -ffast-math and with -ffp-contract=off (no fused multiply-add), so each
 * IEEE double operation rounds as the Python one does and the result is the
 * reference's bit for bit (tests/ch4/test_fast_kernel.py checks it).
 *
 * The hand's wrench (the virtual operator's impedance) stays in Python: it is
 * computed from the box's state before the call, which the ee lag and the
 * contact leave unchanged, and passed in. Layout of the state S and the
 * parameters P: fast_kernel.py (the S_* and P_* offsets), kept in step with
 * the #defines below.
 */
#include <math.h>

/* state */
#define XB 0
#define VB 3
#define WB 6
#define QB 9
#define RB 13
#define XP 22
#define VP 25
#define WP 28
#define QP 31
#define RP 35
#define ZB 44      /* bristle deflection (3) */
#define SLIP 47    /* 1.0 while slipping */
#define TT 48      /* time */
#define NF 49      /* normal force */
#define CA 50      /* contact area */
#define WR 51      /* wrench on the plate (6) */
#define CF 57      /* corner fields (12) */
#define CMD 69     /* inputs: commanded twist (6) */
#define HAND 75    /* hand force, moment (6), world frame */
#define HAVE 81    /* 1.0 with a hand */
#define HH 82      /* the substep h */
#define NSTATE 83

/* parameters */
#define KE 0
#define DE 1
#define KT 2
#define CT 3
#define MUS 4
#define MUK 5
#define TAU 6
#define WEIGHT 7
#define MEFF 8
#define INER 9     /* 3 */
#define HALF 12    /* 3 */
#define LH 15      /* 2 */
#define RMOM 17    /* 6: the whole patch's moments */
#define RPOL 23    /* 2: its polar moment and torsional radius */
#define RECT 25    /* 8: the patch outline, x y pairs, counter-clockwise */
#define NPARAM 33

#define MAXV 16

int softlab_ch4_layout(void) { return NSTATE * 1000 + NPARAM; }

/* contact.clip_polygon: the part of a convex polygon where c0 + cx x + cy y >= 0; returns the new count */
static int clip(const double *px, const double *py, int n, double c0, double cx, double cy,
                double *ox, double *oy, int *same) {
    double vals[MAXV];
    int i, m = 0;
    *same = 0;
    if (n <= 0) return 0; /* nothing left to clip (the reference's min() of nothing is never asked for) */
    for (i = 0; i < n; i++) vals[i] = c0 + cx * px[i] + cy * py[i];
    /* Python's min and max: the first item, replaced by a later one strictly below (above) it */
    double lo = vals[0], hi = vals[0];
    for (i = 1; i < n; i++) {
        if (vals[i] < lo) lo = vals[i];
        if (vals[i] > hi) hi = vals[i];
    }
    if (lo >= 0.0) { *same = 1; return n; }
    if (hi <= 0.0) return 0;
    for (i = 0; i < n; i++) {
        int j = (i + 1) % n;
        double ax = px[i], ay = py[i], bx = px[j], by = py[j], fa = vals[i], fb = vals[j];
        if (fa >= 0.0) {
            ox[m] = ax; oy[m] = ay; m++;
            if (fb < 0.0) {
                double t = fa / (fa - fb);
                ox[m] = ax + t * (bx - ax); oy[m] = ay + t * (by - ay); m++;
            }
        } else if (fb >= 0.0) {
            double t = fa / (fa - fb);
            ox[m] = ax + t * (bx - ax); oy[m] = ay + t * (by - ay); m++;
        }
    }
    return m;
}

/* contact.polygon_moments */
static void moments(const double *px, const double *py, int n, double *mom) {
    double A = 0.0, Sx = 0.0, Sy = 0.0, Ixx = 0.0, Iyy = 0.0, Ixy = 0.0;
    double x0 = px[0], y0 = py[0];
    for (int k = 1; k <= n; k++) {
        int j = k % n;
        double x1 = px[j], y1 = py[j];
        double c = x0 * y1 - x1 * y0;
        A += c;
        Sx += (x0 + x1) * c;
        Sy += (y0 + y1) * c;
        Ixx += (x0 * x0 + x0 * x1 + x1 * x1) * c;
        Iyy += (y0 * y0 + y0 * y1 + y1 * y1) * c;
        Ixy += (x0 * y1 + 2 * x0 * y0 + 2 * x1 * y1 + x1 * y0) * c;
        x0 = x1; y0 = y1;
    }
    mom[0] = A / 2; mom[1] = Sx / 6; mom[2] = Sy / 6; mom[3] = Ixx / 12; mom[4] = Iyy / 12; mom[5] = Ixy / 24;
}

static void zero_wrench(double *S) {
    for (int i = 0; i < 6; i++) S[WR + i] = 0.0;
}

/* TransportSim._contact: force F and moment M on the box, box frame; updates bristle, wrench, fields */
static void contact(double *S, const double *P, double *F, double *M) {
    const double *R = S + RB, *Q = S + RP;
    double r0 = R[0], r1 = R[1], r2 = R[2], r3 = R[3], r4 = R[4], r5 = R[5], r6 = R[6], r7 = R[7], r8 = R[8];
    double s0 = Q[0], s1 = Q[1], s2 = Q[2], s3 = Q[3], s4 = Q[4], s5 = Q[5], s6 = Q[6], s7 = Q[7], s8 = Q[8];
    double a00 = r0 * s0 + r3 * s3 + r6 * s6;
    double a01 = r1 * s0 + r4 * s3 + r7 * s6;
    double a02 = r2 * s0 + r5 * s3 + r8 * s6;
    double a10 = r0 * s1 + r3 * s4 + r6 * s7;
    double a11 = r1 * s1 + r4 * s4 + r7 * s7;
    double a12 = r2 * s1 + r5 * s4 + r8 * s7;
    double a20 = r0 * s2 + r3 * s5 + r6 * s8;
    double a21 = r1 * s2 + r4 * s5 + r7 * s8;
    double a22 = r2 * s2 + r5 * s5 + r8 * s8;
    double ex = S[XP] - S[XB], ey = S[XP + 1] - S[XB + 1], ez = S[XP + 2] - S[XB + 2];
    double d0 = r0 * ex + r3 * ey + r6 * ez;
    double d1 = r1 * ex + r4 * ey + r7 * ez;
    double d2 = r2 * ex + r5 * ey + r8 * ez;
    double wp0 = S[WP], wp1 = S[WP + 1], wp2 = S[WP + 2];
    double wb0 = S[WB], wb1 = S[WB + 1], wb2 = S[WB + 2];
    double wpx = r0 * wp0 + r3 * wp1 + r6 * wp2;
    double wpy = r1 * wp0 + r4 * wp1 + r7 * wp2;
    double wpz = r2 * wp0 + r5 * wp1 + r8 * wp2;
    double Ox = wpx - (r0 * wb0 + r3 * wb1 + r6 * wb2);
    double Oy = wpy - (r1 * wb0 + r4 * wb1 + r7 * wb2);
    double Oz = wpz - (r2 * wb0 + r5 * wb1 + r8 * wb2);
    double gx = S[VP] - S[VB], gy = S[VP + 1] - S[VB + 1], gz = S[VP + 2] - S[VB + 2];
    double Vx = r0 * gx + r3 * gy + r6 * gz - (wpy * d2 - wpz * d1);
    double Vy = r1 * gx + r4 * gy + r7 * gz - (wpz * d0 - wpx * d2);
    /* Vz enters only through v0z */
    double Vz = r2 * gx + r5 * gy + r8 * gz - (wpx * d1 - wpy * d0);
    double hx = P[HALF], hy = P[HALF + 1], hz = P[HALF + 2];
    double ke = P[KE], de = P[DE];
    double v0z = Vz + Ox * d1 - Oy * d0;
    double vxz = Ox * a01 - Oy * a00, vyz = Ox * a11 - Oy * a10;
    double dep0 = d2 + hz, depx = a02, depy = a12;
    double p0 = ke * dep0 + de * v0z, px = ke * depx + de * vxz, py = ke * depy + de * vyz;
    double *cf = S + CF;
    cf[0] = d0; cf[1] = a00; cf[2] = a10; cf[3] = d1; cf[4] = a01; cf[5] = a11;
    cf[6] = dep0; cf[7] = depx; cf[8] = depy; cf[9] = p0; cf[10] = px; cf[11] = py;
    double lx = P[LH], ly = P[LH + 1];
    int cut_dep = !(dep0 - fabs(depx) * lx - fabs(depy) * ly > 0.0);
    int cut_p = !(p0 - fabs(px) * lx - fabs(py) * ly > 0.0);
    double ux = fabs(a00) * lx, vx_ = fabs(a10) * ly;
    double uy = fabs(a01) * lx, vy_ = fabs(a11) * ly;
    int cut_face = !(d0 + ux + vx_ < hx && d0 - ux - vx_ > -hx && d1 + uy + vy_ < hy && d1 - uy - vy_ > -hy);
    double A, Sx, Sy, Ixx, Iyy, Ixy, J, rho;
    int whole = !(cut_dep || cut_p || cut_face);
    if (whole) {
        A = P[RMOM]; Sx = P[RMOM + 1]; Sy = P[RMOM + 2]; Ixx = P[RMOM + 3]; Iyy = P[RMOM + 4]; Ixy = P[RMOM + 5];
        J = P[RPOL]; rho = P[RPOL + 1];
    } else {
        double bx[2][MAXV], by[2][MAXV];
        int cur = 0, n = 4, same;
        for (int i = 0; i < 4; i++) { bx[0][i] = P[RECT + 2 * i]; by[0][i] = P[RECT + 2 * i + 1]; }
#define CLIP(c0, cx, cy)                                                               \
        do {                                                                           \
            int m_ = clip(bx[cur], by[cur], n, (c0), (cx), (cy), bx[1 - cur], by[1 - cur], &same); \
            if (!same) { cur = 1 - cur; n = m_; }                                      \
        } while (0)
        if (cut_dep) CLIP(dep0, depx, depy);
        if (cut_p && n) CLIP(p0, px, py);
        if (cut_face) {
            double cs[4][3] = {{hx - d0, -a00, -a10}, {hx + d0, a00, a10}, {hy - d1, -a01, -a11}, {hy + d1, a01, a11}};
            for (int k = 0; k < 4; k++) {
                if (!n) break;
                CLIP(cs[k][0], cs[k][1], cs[k][2]);
            }
        }
#undef CLIP
        if (!n) {
            S[NF] = 0.0; S[CA] = 0.0;
            S[ZB] = 0.0; S[ZB + 1] = 0.0; S[ZB + 2] = 0.0;
            S[SLIP] = 0.0;
            zero_wrench(S);
            F[0] = F[1] = F[2] = M[0] = M[1] = M[2] = 0.0;
            return;
        }
        double mom[6];
        moments(bx[cur], by[cur], n, mom);
        A = mom[0]; Sx = mom[1]; Sy = mom[2]; Ixx = mom[3]; Iyy = mom[4]; Ixy = mom[5];
        J = rho = 0.0;  /* _polar, below, once the contact is known to press */
    }
    double N = p0 * A + px * Sx + py * Sy;
    double Px = p0 * Sx + px * Ixx + py * Ixy;
    double Py = p0 * Sy + px * Ixy + py * Iyy;
    S[NF] = N;
    S[CA] = A;
    if (N <= 1e-12 || A <= 1e-12) {
        zero_wrench(S);
        F[0] = F[1] = F[2] = M[0] = M[1] = M[2] = 0.0;
        return;
    }
    double xc = Px / N, yc = Py / N;
    double Qx = d0 * N + a00 * Px + a10 * Py;
    double Qy = d1 * N + a01 * Px + a11 * Py;
    double vtx = Vx + Oy * d2 - Oz * d1 + (Oy * a02 - Oz * a01) * xc + (Oy * a12 - Oz * a11) * yc;
    double vty = Vy + Oz * d0 - Ox * d2 + (Oz * a00 - Ox * a02) * xc + (Oz * a10 - Ox * a12) * yc;
    if (!whole) {  /* _polar(A, Sx, Sy, Ixx, Iyy) */
        double ax = Sx / A, ay = Sy / A;
        double Jr = Ixx + Iyy - A * (ax * ax + ay * ay);
        J = (1e-12 > Jr) ? 1e-12 : Jr;  /* Python's max(Jr, 1e-12) */
        rho = 0.94 * sqrt(J / A);
    }
    double h = S[HH];
    double z0 = S[ZB] + vtx * h, z1 = S[ZB + 1] + vty * h, z2 = S[ZB + 2] + Oz * h;
    double kt = P[KT];
    double Kt = kt * A, Kr = kt * J;
    double Fe0 = Kt * z0, Fe1 = Kt * z1, Me = Kr * z2;
    int slipping = S[SLIP] != 0.0;
    double mu = slipping ? P[MUK] : P[MUS];
    double fmax = mu * N, mmax = mu * rho * N;
    double s2_ = (Fe0 * Fe0 + Fe1 * Fe1) / (fmax * fmax) + (Me * Me) / (mmax * mmax);
    double Ft0, Ft1, Mn;
    if (s2_ > 1.0) {
        double k = 1.0 / sqrt(s2_);
        z0 = z0 * k; z1 = z1 * k; z2 = z2 * k;
        Ft0 = Fe0 * k; Ft1 = Fe1 * k; Mn = Me * k;
        S[SLIP] = 1.0;
    } else {
        double ct = P[CT];
        Ft0 = Fe0 + ct * A * vtx; Ft1 = Fe1 + ct * A * vty; Mn = Me + ct * J * Oz;
        if (slipping) {
            double fk = P[MUK] * N, mk = P[MUK] * rho * N;
            S[SLIP] = ((Fe0 * Fe0 + Fe1 * Fe1) / (fk * fk) + (Me * Me) / (mk * mk) >= 1.0) ? 1.0 : 0.0;
        }
    }
    S[ZB] = z0; S[ZB + 1] = z1; S[ZB + 2] = z2;
    double qcx = d0 + a00 * xc + a10 * yc, qcy = d1 + a01 * xc + a11 * yc;
    double F0 = Ft0, F1 = Ft1, F2 = N;
    double M0 = Qy + hz * Ft1;
    double M1 = -Qx - hz * Ft0;
    double M2 = qcx * Ft1 - qcy * Ft0 + Mn;
    double mx = -(M0 - (d1 * F2 - d2 * F1));
    double my = -(M1 - (d2 * F0 - d0 * F2));
    double mz = -(M2 - (d0 * F1 - d1 * F0));
    double *w = S + WR;
    w[0] = -(a00 * F0 + a01 * F1 + a02 * F2);
    w[1] = -(a10 * F0 + a11 * F1 + a12 * F2);
    w[2] = -(a20 * F0 + a21 * F1 + a22 * F2);
    w[3] = a00 * mx + a01 * my + a02 * mz;
    w[4] = a10 * mx + a11 * my + a12 * mz;
    w[5] = a20 * mx + a21 * my + a22 * mz;
    F[0] = F0; F[1] = F1; F[2] = F2;
    M[0] = M0; M[1] = M1; M[2] = M2;
}

/* world._mat9 */
static void mat9(const double *q, double *R) {
    double w = q[0], x = q[1], y = q[2], z = q[3];
    R[0] = 1 - 2 * (y * y + z * z); R[1] = 2 * (x * y - w * z); R[2] = 2 * (x * z + w * y);
    R[3] = 2 * (x * y + w * z); R[4] = 1 - 2 * (x * x + z * z); R[5] = 2 * (y * z - w * x);
    R[6] = 2 * (x * z - w * y); R[7] = 2 * (y * z + w * x); R[8] = 1 - 2 * (x * x + y * y);
}

/* world._rotate: q <- dq q (renormalised), R its matrix */
static void rotate(double *q, double *R, double wx, double wy, double wz, double dt) {
    double n = sqrt(wx * wx + wy * wy + wz * wz);
    if (n * dt < 1e-15) {
        mat9(q, R);
        return;
    }
    double half = 0.5 * n * dt;
    double s = sin(half) / n;
    double dw = cos(half), dx = wx * s, dy = wy * s, dz = wz * s;
    double w = q[0], x = q[1], y = q[2], z = q[3];
    double a = dw * w - dx * x - dy * y - dz * z;
    double b = dw * x + dx * w + dy * z - dz * y;
    double c = dw * y - dx * z + dy * w + dz * x;
    double d = dw * z + dx * y - dy * x + dz * w;
    double k = 1.0 / sqrt(a * a + b * b + c * c + d * d);
    q[0] = a * k; q[1] = b * k; q[2] = c * k; q[3] = d * k;
    mat9(q, R);
}

/* TransportSim._substep (the hand's wrench given in S[HAND..]) */
void softlab_ch4_substep(double *S, const double *P) {
    double h = S[HH];
    double a = h / (P[TAU] + h);
    const double *c = S + CMD;
    double v0 = S[VP], v1 = S[VP + 1], v2 = S[VP + 2];
    double w0 = S[WP], w1 = S[WP + 1], w2 = S[WP + 2];
    v0 = v0 + a * (c[0] - v0); v1 = v1 + a * (c[1] - v1); v2 = v2 + a * (c[2] - v2);
    w0 = w0 + a * (c[3] - w0); w1 = w1 + a * (c[4] - w1); w2 = w2 + a * (c[5] - w2);
    S[VP] = v0; S[VP + 1] = v1; S[VP + 2] = v2;
    S[WP] = w0; S[WP + 1] = w1; S[WP + 2] = w2;
    double f[3], Mc[3];
    contact(S, P, f, Mc);
    double f0 = f[0], f1 = f[1], f2 = f[2], M0 = Mc[0], M1 = Mc[1], M2 = Mc[2];
    const double *R = S + RB;
    double r0 = R[0], r1 = R[1], r2 = R[2], r3 = R[3], r4 = R[4], r5 = R[5], r6 = R[6], r7 = R[7], r8 = R[8];
    double Fx = r0 * f0 + r1 * f1 + r2 * f2;
    double Fy = r3 * f0 + r4 * f1 + r5 * f2 - P[WEIGHT];
    double Fz = r6 * f0 + r7 * f1 + r8 * f2;
    if (S[HAVE] != 0.0) {
        const double *H = S + HAND;
        double hx = H[0], hy = H[1], hzf = H[2], mx = H[3], my = H[4], mz = H[5];
        Fx += hx;
        Fy += hy;
        Fz += hzf;
        double hz = P[HALF + 2];
        double fbx = r0 * hx + r3 * hy + r6 * hzf;
        double fby = r1 * hx + r4 * hy + r7 * hzf;
        M0 += r0 * mx + r3 * my + r6 * mz - hz * fby;
        M1 += r1 * mx + r4 * my + r7 * mz + hz * fbx;
        M2 += r2 * mx + r5 * my + r8 * mz;
    }
    double k = h / P[MEFF];
    double vb0 = S[VB] + Fx * k, vb1 = S[VB + 1] + Fy * k, vb2 = S[VB + 2] + Fz * k;
    double wb0 = S[WB], wb1 = S[WB + 1], wb2 = S[WB + 2];
    double wx = r0 * wb0 + r3 * wb1 + r6 * wb2;
    double wy = r1 * wb0 + r4 * wb1 + r7 * wb2;
    double wz = r2 * wb0 + r5 * wb1 + r8 * wb2;
    double I0 = P[INER], I1 = P[INER + 1], I2 = P[INER + 2];
    wx += h * (M0 - (wy * I2 * wz - wz * I1 * wy)) / I0;
    wy += h * (M1 - (wz * I0 * wx - wx * I2 * wz)) / I1;
    wz += h * (M2 - (wx * I1 * wy - wy * I0 * wx)) / I2;
    wb0 = r0 * wx + r1 * wy + r2 * wz;
    wb1 = r3 * wx + r4 * wy + r5 * wz;
    wb2 = r6 * wx + r7 * wy + r8 * wz;
    S[VB] = vb0; S[VB + 1] = vb1; S[VB + 2] = vb2;
    S[WB] = wb0; S[WB + 1] = wb1; S[WB + 2] = wb2;
    S[XB] = S[XB] + vb0 * h; S[XB + 1] = S[XB + 1] + vb1 * h; S[XB + 2] = S[XB + 2] + vb2 * h;
    rotate(S + QB, S + RB, wb0, wb1, wb2, h);
    S[XP] = S[XP] + v0 * h; S[XP + 1] = S[XP + 1] + v1 * h; S[XP + 2] = S[XP + 2] + v2 * h;
    if (w0 != 0.0 || w1 != 0.0 || w2 != 0.0) rotate(S + QP, S + RP, w0, w1, w2, h);
    S[TT] += h;
}

/* ---- the virtual operator's hand (operator.py: Operator.impedance), for softlab_ch4_step ----
 * Its parameters O change at the operator's planning instants only (fast_kernel.py copies them in after
 * each plan); O[O_TAU] is the time since the plan, set before every world step. */
#define O_TAU 0
#define O_HZ 1
#define O_XG 2      /* 3 */
#define O_VG 5      /* 3 */
#define O_HASU 8    /* 1.0 with a path direction u */
#define O_U 9       /* 3 */
#define O_TOL 12
#define O_K 13      /* 9 */
#define O_D 22      /* 9 */
#define O_PUSH 31
#define O_GRIP 32
#define O_PF 33     /* push factor */
#define O_NOISE 34  /* 6 */
#define O_CARRIED 40
#define O_RREF 41   /* 9 */
#define O_KROT 50
#define O_DR 51
#define O_WREF 52   /* 3 */
#define NOP 55

int softlab_ch4_operator_layout(void) { return NOP; }

static void impedance(const double *S, const double *O, double *H) {
    const double *R = S + RB;
    double r0 = R[0], r1 = R[1], r2 = R[2], r3 = R[3], r4 = R[4], r5 = R[5], r6 = R[6], r7 = R[7], r8 = R[8];
    double hz = O[O_HZ];
    double rx = r2 * hz, ry = r5 * hz, rz = r8 * hz;
    double xb0 = S[XB], xb1 = S[XB + 1], xb2 = S[XB + 2];
    double vb0 = S[VB], vb1 = S[VB + 1], vb2 = S[VB + 2];
    double wb0 = S[WB], wb1 = S[WB + 1], wb2 = S[WB + 2];
    double tau = O[O_TAU];
    const double *xG = O + O_XG, *vG = O + O_VG;
    double ex = xG[0] + vG[0] * tau - (xb0 + rx);
    double ey = xG[1] + vG[1] * tau - (xb1 + ry);
    double ez = xG[2] + vG[2] * tau - (xb2 + rz);
    double dvx = vG[0] - (vb0 + wb1 * rz - wb2 * ry);
    double dvy = vG[1] - (vb1 + wb2 * rx - wb0 * rz);
    double dvz = vG[2] - (vb2 + wb0 * ry - wb1 * rx);
    double ax_, ay_, az_;
    if (O[O_HASU] != 0.0) {
        double u0 = O[O_U], u1 = O[O_U + 1], u2 = O[O_U + 2];
        double s = ex * u0 + ey * u1 + ez * u2;
        ax_ = s * u0; ay_ = s * u1; az_ = s * u2;
    } else {
        ax_ = ay_ = az_ = 0.0;
    }
    double px = ex - ax_, py = ey - ay_, pz = ez - az_;
    double n_perp = sqrt(px * px + py * py + pz * pz);
    double k;
    if (n_perp > 1e-12) {
        double d = n_perp - O[O_TOL];
        k = ((0.0 > d) ? 0.0 : d) / n_perp;  /* Python's max(d, 0.0) */
    } else {
        k = 0.0;
    }
    ex = ax_ + k * px; ey = ay_ + k * py; ez = az_ + k * pz;
    const double *K = O + O_K, *D = O + O_D;
    double Fx = K[0] * ex + K[1] * ey + K[2] * ez + D[0] * dvx + D[1] * dvy + D[2] * dvz;
    double Fy = K[3] * ex + K[4] * ey + K[5] * ez + D[3] * dvx + D[4] * dvy + D[5] * dvz;
    double Fz = K[6] * ex + K[7] * ey + K[8] * ez + D[6] * dvx + D[7] * dvy + D[8] * dvz;
    double fn = Fx * r2 + Fy * r5 + Fz * r8;
    double tx = Fx - fn * r2, ty = Fy - fn * r5, tz = Fz - fn * r8;
    double push = (O[O_PUSH] + O[O_GRIP] * sqrt(tx * tx + ty * ty + tz * tz)) * O[O_PF];
    const double *n = O + O_NOISE;
    Fx += -push * r2 + n[0];
    Fy += -push * r5 + O[O_CARRIED] + n[1];
    Fz += -push * r8 + n[2];
    const double *q = O + O_RREF;
    double e21 = q[6] * r3 + q[7] * r4 + q[8] * r5;
    double e12 = q[3] * r6 + q[4] * r7 + q[5] * r8;
    double e02 = q[0] * r6 + q[1] * r7 + q[2] * r8;
    double e20 = q[6] * r0 + q[7] * r1 + q[8] * r2;
    double e10 = q[3] * r0 + q[4] * r1 + q[5] * r2;
    double e01 = q[0] * r3 + q[1] * r4 + q[2] * r5;
    double kr = 0.5 * O[O_KROT], dr = O[O_DR];
    const double *wr = O + O_WREF;
    H[0] = Fx; H[1] = Fy; H[2] = Fz;
    H[3] = kr * (e21 - e12) + dr * (wr[0] - wb0) + n[3];
    H[4] = kr * (e02 - e20) + dr * (wr[1] - wb1) + n[4];
    H[5] = kr * (e10 - e01) + dr * (wr[2] - wb2) + n[5];
}

void softlab_ch4_substep(double *S, const double *P);

/* n substeps of TransportSim.step with the virtual operator's hand computed here at each (O given) */
void softlab_ch4_step(double *S, const double *P, const double *O, int n) {
    for (int i = 0; i < n; i++) {
        impedance(S, O, S + HAND);
        S[HAVE] = 1.0;
        softlab_ch4_substep(S, P);
    }
}

/* ---- the force controller's arithmetic (controller.py: ForceController.step_floats up to ruckig) ----
 * The tare and sign, the finiteness test, the fixed-gain filter, Alg. 2's kernel (algorithms._ep_kernel;
 * SP takes its e_f and -m_c), xi = K_c e_c, the target's norm bound and the direction-scaled axis limits
 * (_smooth, _axis_limits). ruckig's step and the clip after it stay in Python. Layout of K: the K_*
 * offsets below and in fast_kernel.py. */
#define K_W 0        /* inputs: raw wrench (6), the smoother's velocity (6) and acceleration (6) */
#define K_V 6
#define K_A 12
#define K_X 18       /* outputs: filtered wrench, e_c, xi_d, target, axis acceleration and jerk limits */
#define K_E 24
#define K_XI 30
#define K_TG 36
#define K_AM 42
#define K_JM 48
#define K_FN 54      /* f_n, f_t, m_n, p_min */
#define K_BIAS 58    /* state */
#define K_SIGN 64
#define K_STARTED 65
#define K_XF 66
#define K_XD 72
#define K_N 78       /* the unit normal */
#define K_DT 81      /* constants */
#define K_GF 82
#define K_GFR 83
#define K_GM 84
#define K_GMR 85
#define K_FMIN 86
#define K_FMAX 87
#define K_MUS 88
#define K_MUT 89
#define K_KMB 90
#define K_GINV 91
#define K_EP 100
#define K_KF 101
#define K_KM 102
#define K_VAIM 103
#define K_WAIM 104
#define K_AMAX 105
#define K_JMAX 106
#define K_AAMAX 107
#define K_JJMAX 108
#define K_TEPS 109
#define K_NV 110
#define K_VERTS 111  /* x y pairs */

int softlab_ch4_control_layout(void) { return K_VERTS; }

/* controller._axis_limits, writing (a0, a1, a2) and (j0, j1, j2) */
static void axis_limits(double d0, double d1, double d2, double c0, double c1, double c2,
                        double a_lim, double j_lim, double *am, double *jm) {
    double dn = sqrt(d0 * d0 + d1 * d1 + d2 * d2);
    double f0, f1, f2;
    if (dn > 1e-12) {
        f0 = fabs(d0) / dn; f1 = fabs(d1) / dn; f2 = fabs(d2) / dn;
        f0 = f0 > 1e-3 ? f0 : 1e-3;
        f1 = f1 > 1e-3 ? f1 : 1e-3;
        f2 = f2 > 1e-3 ? f2 : 1e-3;
    } else {
        f0 = f1 = f2 = 1e-3;
    }
    double a0 = a_lim * f0, a1 = a_lim * f1, a2 = a_lim * f2;
    double g0 = fabs(c0) * (1.0 + 1e-9) + 1e-12;
    double g1 = fabs(c1) * (1.0 + 1e-9) + 1e-12;
    double g2 = fabs(c2) * (1.0 + 1e-9) + 1e-12;
    am[0] = a0 > g0 ? a0 : g0; am[1] = a1 > g1 ? a1 : g1; am[2] = a2 > g2 ? a2 : g2;
    jm[0] = j_lim * f0; jm[1] = j_lim * f1; jm[2] = j_lim * f2;
}

/* returns 1 (and changes nothing) when the tared sample is not finite */
int softlab_ch4_control(double *K) {
    double sign = K[K_SIGN];
    const double *w = K + K_W, *b = K + K_BIAS;
    double z0 = sign * (w[0] - b[0]), z1 = sign * (w[1] - b[1]), z2 = sign * (w[2] - b[2]);
    double z3 = sign * (w[3] - b[3]), z4 = sign * (w[4] - b[4]), z5 = sign * (w[5] - b[5]);
    if (z0 * 0.0 + z1 * 0.0 + z2 * 0.0 + z3 * 0.0 + z4 * 0.0 + z5 * 0.0 != 0.0) return 1;
    double x0, x1, x2, x3, x4, x5;
    double *xd = K + K_XD;
    if (K[K_STARTED] == 0.0) {
        x0 = z0; x1 = z1; x2 = z2; x3 = z3; x4 = z4; x5 = z5;
        for (int i = 0; i < 6; i++) xd[i] = 0.0;
        K[K_STARTED] = 1.0;
    } else {
        double dt = K[K_DT], gf = K[K_GF], gfr = K[K_GFR], gm = K[K_GM], gmr = K[K_GMR];
        const double *xf = K + K_XF;
        double p, r;
        p = xf[0] + dt * xd[0]; r = z0 - p; x0 = p + gf * r; xd[0] = xd[0] + gfr * r;
        p = xf[1] + dt * xd[1]; r = z1 - p; x1 = p + gf * r; xd[1] = xd[1] + gfr * r;
        p = xf[2] + dt * xd[2]; r = z2 - p; x2 = p + gf * r; xd[2] = xd[2] + gfr * r;
        p = xf[3] + dt * xd[3]; r = z3 - p; x3 = p + gm * r; xd[3] = xd[3] + gmr * r;
        p = xf[4] + dt * xd[4]; r = z4 - p; x4 = p + gm * r; xd[4] = xd[4] + gmr * r;
        p = xf[5] + dt * xd[5]; r = z5 - p; x5 = p + gm * r; xd[5] = xd[5] + gmr * r;
    }
    double *xf = K + K_XF, *xo = K + K_X;
    xf[0] = xo[0] = x0; xf[1] = xo[1] = x1; xf[2] = xo[2] = x2;
    xf[3] = xo[3] = x3; xf[4] = xo[4] = x4; xf[5] = xo[5] = x5;
    /* algorithms._ep_kernel(x0..x5, nx, ny, nz, f_min, f_max, mu_s, mu_t, k_mb, ginv, verts) */
    double fx = x0, fy = x1, fz = x2, mx = x3, my = x4, mz = x5;
    double nx = K[K_N], ny = K[K_N + 1], nz = K[K_N + 2];
    double f_min = K[K_FMIN], f_max = K[K_FMAX];
    double f_n = fx * nx + fy * ny + fz * nz;
    double tx = fx - f_n * nx, ty = fy - f_n * ny, tz = fz - f_n * nz;
    double f_t = sqrt(tx * tx + ty * ty + tz * tz);
    double s;
    if (f_n <= f_min) s = f_min - f_n;
    else if (f_n >= f_max) s = f_max - f_n;
    else s = 0.0;
    double efx = s * nx, efy = s * ny, efz = s * nz;
    double limit = f_n > 0.0 ? K[K_MUS] * f_n : 0.0;
    if (f_t > limit && f_t >= K[K_TEPS]) {
        double k = -(f_t - limit) / f_t;
        efx += k * tx;
        efy += k * ty;
        efz += k * tz;
    }
    double m_n = mx * nx + my * ny + mz * nz;
    double r0 = fz, r1 = -my, r2 = mx;
    const double *g = K + K_GINV;
    double p0 = g[0] * r0 + g[1] * r1 + g[2] * r2;
    double a = g[3] * r0 + g[4] * r1 + g[5] * r2;
    double bb = g[6] * r0 + g[7] * r1 + g[8] * r2;
    double p_min = INFINITY;
    int nv = (int)K[K_NV];
    for (int i = 0; i < nv; i++) {
        double p = p0 + a * K[K_VERTS + 2 * i] + bb * K[K_VERTS + 2 * i + 1];
        if (p < p_min) p_min = p;
    }
    double emx = 0.0, emy = 0.0, emz = 0.0;
    if (p_min <= 0.0) {
        double bx = mx - m_n * nx, by = my - m_n * ny, bz = mz - m_n * nz;
        double mt = sqrt(bx * bx + by * by + bz * bz);
        if (mt >= K[K_TEPS]) {
            double k = -K[K_KMB] * (-p_min) / mt;
            emx = k * bx; emy = k * by; emz = k * bz;
        }
    }
    limit = f_n > 0.0 ? K[K_MUT] * f_n : 0.0;
    double am = fabs(m_n);
    if (am > limit) {
        double k = -(am - limit) * (m_n > 0.0 ? 1.0 : -1.0);
        emx += k * nx;
        emy += k * ny;
        emz += k * nz;
    }
    double *e = K + K_E;
    e[0] = efx; e[1] = efy; e[2] = efz;
    if (K[K_EP] != 0.0) { e[3] = emx; e[4] = emy; e[5] = emz; }
    else { e[3] = -x3; e[4] = -x4; e[5] = -x5; }
    K[K_FN] = f_n; K[K_FN + 1] = f_t; K[K_FN + 2] = m_n; K[K_FN + 3] = p_min;
    double kf = K[K_KF], km = K[K_KM];
    double *xi = K + K_XI;
    xi[0] = kf * e[0]; xi[1] = kf * e[1]; xi[2] = kf * e[2];
    xi[3] = km * e[3]; xi[4] = km * e[4]; xi[5] = km * e[5];
    /* _smooth, before ruckig: the norm bounds on the target, then the axis limits */
    double vx = xi[0], vy = xi[1], vz = xi[2], wx = xi[3], wy = xi[4], wz = xi[5];
    double vaim = K[K_VAIM], waim = K[K_WAIM];
    s = sqrt(vx * vx + vy * vy + vz * vz);
    if (s > vaim) {
        double k = vaim / s;
        vx = vx * k; vy = vy * k; vz = vz * k;
    }
    s = sqrt(wx * wx + wy * wy + wz * wz);
    if (s > waim) {
        double k = waim / s;
        wx = wx * k; wy = wy * k; wz = wz * k;
    }
    double *tg = K + K_TG;
    tg[0] = vx; tg[1] = vy; tg[2] = vz; tg[3] = wx; tg[4] = wy; tg[5] = wz;
    const double *v = K + K_V, *ac = K + K_A;
    axis_limits(vx - v[0], vy - v[1], vz - v[2], ac[0], ac[1], ac[2], K[K_AMAX], K[K_JMAX], K + K_AM, K + K_JM);
    axis_limits(wx - v[3], wy - v[4], wz - v[5], ac[3], ac[4], ac[5], K[K_AAMAX], K[K_JJMAX],
                K + K_AM + 3, K + K_JM + 3);
    return 0;
}

/* softlab_ch4_control, then the smoothing of ch4_smoother.cpp (ruckig and the norm clip; the function
 * comes from that library, as a pointer: this file stays C, built in a fraction of a second). The
 * smoother's velocity and acceleration live in K[K_V..], K[K_A..] (the new twist is K[K_V..] after the
 * call). Returns 1 when the sample is not finite (nothing smoothed), else 2 * the smoother's flags. */
typedef int (*softlab_ch4_smooth_fn)(void *, const double *, const double *, const double *, double *, double *);

int softlab_ch4_control_smoothed(double *K, void *smoother, softlab_ch4_smooth_fn smooth) {
    if (softlab_ch4_control(K)) return 1;
    return 2 * smooth(smoother, K + K_TG, K + K_AM, K + K_JM, K + K_V, K + K_A);
}

/* ---- many whole control cycles in one call (the trial's batch: trial.py Trial.batch) ----
 * One cycle is what the per-cycle path does between two ticks of the control loop, in its order:
 *   the sim F/T sample (netft.py SimNetFT._sample: the plate's wrench + bias - offset + noise row k),
 *   the arm's pose, the F/T guard's reading checks (limits.py LimitGuard.read), the controller's stamp
 *   check and fused step (fast_control.py ControlKernel.step_floats: softlab_ch4_control_smoothed),
 *   the twist into the base frame (Trial.step: R [v w]), the arm guard's checks (LimitGuard._command_twist)
 *   and the command into S[CMD], the trial phase's test, then the loop's clock tick: the world's
 *   substeps with the operator's hand (softlab_ch4_step), the operator's after_step arithmetic
 *   (operator.py Operator.after_step up to the plan) and the virtual clock's t += dt.
 * A cycle that needs Python is not started ("stop before": nothing of it is changed) when what it needs is
 * known at its start: the e-stop flag, the current phase's operator test, the end of the noise rows, a
 * reading the guards would refuse, a stamp that did not advance, a sample the controller refuses (it
 * changes nothing then). Three things are known only after the controller has stepped: the arm guard
 * would change the twist, the approach phase ends (f_n >= contact_force), or the cycle is a record tick
 * (then Python records it); the call then returns a partial cycle (B_STAGE 1: the twist not yet
 * commanded; 2: commanded) and Python completes it through the per-cycle path from that point
 * (Trial._finish: the command, the phase test, the record; the loop's world step). A cycle whose operator plan is due
 * (after its world step) is whole here, and Python runs the plan before the next cycle (Operator.plan).
 * Layout of B: the B_* offsets below and in fast_kernel.py. */
#define B_TC 0          /* in/out: the virtual clock's time at the next cycle */
#define B_TICK 1        /* in/out: the next cycle's tick index */
#define B_VLAST 2       /* in/out: the arm guard's last linear command (3) and its time */
#define B_TLAST 5
#define B_HSTAMP 6      /* in/out: the controller has a last stamp, and the stamp */
#define B_STAMP 7
#define B_NK 8          /* in/out: the F/T's next noise row */
#define B_STARTED 9     /* in/out: the operator's started, contact_time, t_start, since_plan */
#define B_CTIME 10
#define B_TSTART 11
#define B_SINCE 12
#define B_FALLBACK 13   /* out: the controller's fallback and clip flags counted */
#define B_CLIP 14
#define B_DONE 15       /* out: whole cycles run, why the call returned */
#define B_REASON 16
#define B_POSE 17       /* out: the last pose read: rotation (9), position (3) */
#define B_PW 29         /* out: a partial cycle's F/T sample (6) and base-frame twist (6) */
#define B_PCMD 35
#define B_STAGE 41      /* out: 0 none, 1 partial before the command, 2 partial after it */
#define B_NCTRL 42      /* out: controller steps run (whole and partial cycles) */
#define B_NCMD 43       /* out: commands written into S[CMD] */
#define B_NMAX 44       /* in: at most this many whole cycles */
#define B_PHASE 45      /* in: 0 approach, 1 contact, 2 transport, 3 place */
#define B_BMO 46        /* in: the F/T's bias minus offset (6) */
#define B_NN 52         /* in: noise rows */
#define B_DT 53         /* constants: the loop's dt, record_every, substeps, contact force */
#define B_RE 54
#define B_NSUB 55
#define B_CF 56
#define B_REACT 57      /* the operator's reaction time and planning period */
#define B_PLAN 58
#define B_AG 59         /* the arm guard: present; has/value of vmax, wmax, amax; has a box, lo (3), hi (3) */
#define B_HV 60
#define B_VMAX 61
#define B_HW 62
#define B_WMAX 63
#define B_HA 64
#define B_AMAX 65
#define B_HBOX 66
#define B_LO 67
#define B_HI 70
#define B_FG 73         /* the F/T guard: present; has/value of max_force, max_torque */
#define B_HF 74
#define B_FMAX 75
#define B_HM 76
#define B_MMAX 77
#define NB 78

enum { R_MAX = 1, R_ESTOP, R_RECORD, R_PHASE, R_NOISE, R_READING, R_STALE, R_CONTROL, R_PLAN, R_GUARD, R_CONTACT };

int softlab_ch4_cycles_layout(void) { return NB; }

int softlab_ch4_cycles(double *S, const double *P, double *O, double *K, void *smoother,
                       softlab_ch4_smooth_fn smooth, double *B, const double *noise, const volatile int *estop) {
    double tc = B[B_TC];
    long tick = (long)B[B_TICK];
    double l0 = B[B_VLAST], l1 = B[B_VLAST + 1], l2 = B[B_VLAST + 2], t_last = B[B_TLAST];
    int have_stamp = B[B_HSTAMP] != 0.0;
    double last_stamp = B[B_STAMP];
    long k = (long)B[B_NK], nn = (long)B[B_NN];
    int started = B[B_STARTED] != 0.0;
    double ctime = B[B_CTIME], t_start = B[B_TSTART], since = B[B_SINCE];
    const long n_max = (long)B[B_NMAX], re = (long)B[B_RE];
    const int phase = (int)B[B_PHASE], nsub = (int)B[B_NSUB];
    const double dt = B[B_DT], react = B[B_REACT], plan_dt = B[B_PLAN], cf = B[B_CF];
    const int ag = B[B_AG] != 0.0, fg = B[B_FG] != 0.0;
    const double *bmo = B + B_BMO;
    long done = 0, nctrl = 0, ncmd = 0;
    int reason = 0, stage = 0;
    double fallback = 0.0, clip = 0.0;
    double *pose = B + B_POSE;
    for (;;) {
        /* -- stop before the cycle: what is known at its start -- */
        if (done >= n_max) { reason = R_MAX; break; }
        if (*estop) { reason = R_ESTOP; break; }
        int record = tick % re == 0;  /* a record tick: run up to its command, Python records it */
        if (phase == 1 && started) { reason = R_PHASE; break; }  /* contact -> transport at this cycle */
        if (k >= nn) { reason = R_NOISE; break; }
        const double *R = S + RP, *X = S + XP;
        double r0 = R[0], r1 = R[1], r2 = R[2], r3 = R[3], r4 = R[4], r5 = R[5], r6 = R[6], r7 = R[7], r8 = R[8];
        double px = X[0], py = X[1], pz = X[2];
        /* the pose reading (the arm guard's check; without a guard Python sees it too): every number finite */
        if (r0 * 0.0 + r1 * 0.0 + r2 * 0.0 + px * 0.0 + r3 * 0.0 + r4 * 0.0 + r5 * 0.0 + py * 0.0
                  + r6 * 0.0 + r7 * 0.0 + r8 * 0.0 + pz * 0.0 != 0.0) { reason = R_READING; break; }
        const double *nz = noise + 6 * k;
        double w0 = S[WR] + bmo[0] + nz[0], w1 = S[WR + 1] + bmo[1] + nz[1], w2 = S[WR + 2] + bmo[2] + nz[2];
        double w3 = S[WR + 3] + bmo[3] + nz[3], w4 = S[WR + 4] + bmo[4] + nz[4], w5 = S[WR + 5] + bmo[5] + nz[5];
        double stamp = S[TT];
        if (fg) {  /* LimitGuard.read: the sum's finiteness, then the norms */
            double s = 0.0;
            s += w0; s += w1; s += w2; s += w3; s += w4; s += w5;
            if (s - s != 0.0 || stamp - stamp != 0.0) { reason = R_READING; break; }
            if (B[B_HF] != 0.0 && sqrt(w0 * w0 + w1 * w1 + w2 * w2) > B[B_FMAX]) { reason = R_READING; break; }
            if (B[B_HM] != 0.0 && sqrt(w3 * w3 + w4 * w4 + w5 * w5) > B[B_MMAX]) { reason = R_READING; break; }
        }
        if (have_stamp && stamp <= last_stamp) { reason = R_STALE; break; }
        /* -- the controller (changes K and the smoother: from here on the cycle is under way) -- */
        K[K_W] = w0; K[K_W + 1] = w1; K[K_W + 2] = w2; K[K_W + 3] = w3; K[K_W + 4] = w4; K[K_W + 5] = w5;
        int r = softlab_ch4_control_smoothed(K, smoother, smooth);
        if (r & 1) { reason = R_CONTROL; break; }  /* the sample is refused and nothing changed */
        nctrl++;
        k++;
        have_stamp = 1;
        last_stamp = stamp;
        fallback += (double)((r >> 1) & 1);
        clip += (double)((r >> 2) & 1);
        pose[0] = r0; pose[1] = r1; pose[2] = r2; pose[3] = r3; pose[4] = r4; pose[5] = r5;
        pose[6] = r6; pose[7] = r7; pose[8] = r8; pose[9] = px; pose[10] = py; pose[11] = pz;
        const double *tw = K + K_V;
        double v0 = tw[0], v1 = tw[1], v2 = tw[2], a0 = tw[3], a1 = tw[4], a2 = tw[5];
        double c0 = r0 * v0 + r1 * v1 + r2 * v2, c1 = r3 * v0 + r4 * v1 + r5 * v2, c2 = r6 * v0 + r7 * v1 + r8 * v2;
        double c3 = r0 * a0 + r1 * a1 + r2 * a2, c4 = r3 * a0 + r4 * a1 + r5 * a2, c5 = r6 * a0 + r7 * a1 + r8 * a2;
        double *pw = B + B_PW, *pc = B + B_PCMD;
        pw[0] = w0; pw[1] = w1; pw[2] = w2; pw[3] = w3; pw[4] = w4; pw[5] = w5;
        pc[0] = c0; pc[1] = c1; pc[2] = c2; pc[3] = c3; pc[4] = c4; pc[5] = c5;
        if (ag) {  /* LimitGuard._command_twist would pass this twist unchanged (its operations, its order) */
            int bind = c0 * 0.0 + c1 * 0.0 + c2 * 0.0 + c3 * 0.0 + c4 * 0.0 + c5 * 0.0 != 0.0;
            if (!bind && B[B_HV] != 0.0 && sqrt(c0 * c0 + c1 * c1 + c2 * c2) > B[B_VMAX]) bind = 1;
            if (!bind && B[B_HW] != 0.0 && sqrt(c3 * c3 + c4 * c4 + c5 * c5) > B[B_WMAX]) bind = 1;
            if (!bind && B[B_HA] != 0.0) {
                double h = tc - t_last;
                if (h < 0.0) h = 0.0;
                double d0 = c0 - l0, d1 = c1 - l1, d2 = c2 - l2;
                if (sqrt(d0 * d0 + d1 * d1 + d2 * d2) > B[B_AMAX] * h + 1e-12) bind = 1;
            }
            if (!bind && B[B_HBOX] != 0.0) {
                double t = px + py + pz;
                if (t - t != 0.0) bind = 1;
                const double *lo = B + B_LO, *hi = B + B_HI;
                double p[3] = {px, py, pz}, v[3] = {c0, c1, c2};
                for (int i = 0; i < 3 && !bind; i++)
                    if ((p[i] <= lo[i] && v[i] < 0) || (p[i] >= hi[i] && v[i] > 0)) bind = 1;
            }
            if (bind) { reason = R_GUARD; stage = 1; break; }
            l0 = c0; l1 = c1; l2 = c2;
            t_last = tc;
        }
        S[CMD] = c0; S[CMD + 1] = c1; S[CMD + 2] = c2; S[CMD + 3] = c3; S[CMD + 4] = c4; S[CMD + 5] = c5;
        ncmd++;
        if (record) { reason = R_RECORD; stage = 2; break; }
        if (phase == 0 && K[K_FN] >= cf) { reason = R_CONTACT; stage = 2; break; }  /* approach -> contact */
        /* -- the loop's tick: the world's step (Compiled.step), the operator's after_step, the clock -- */
        O[O_TAU] = since;
        softlab_ch4_step(S, P, O, nsub);
        if (!started && S[NF] > 0.0) {
            ctime += dt;
            if (ctime >= react) { started = 1; t_start = S[TT]; }
        }
        since += dt;
        tc += dt;
        tick++;
        done++;
        if (!(since + 1e-12 < plan_dt)) { reason = R_PLAN; break; }
    }
    B[B_TC] = tc; B[B_TICK] = (double)tick;
    B[B_VLAST] = l0; B[B_VLAST + 1] = l1; B[B_VLAST + 2] = l2; B[B_TLAST] = t_last;
    B[B_HSTAMP] = have_stamp ? 1.0 : 0.0; B[B_STAMP] = last_stamp;
    B[B_NK] = (double)k;
    B[B_STARTED] = started ? 1.0 : 0.0; B[B_CTIME] = ctime; B[B_TSTART] = t_start; B[B_SINCE] = since;
    B[B_FALLBACK] = fallback; B[B_CLIP] = clip;
    B[B_DONE] = (double)done; B[B_REASON] = (double)reason; B[B_STAGE] = (double)stage;
    B[B_NCTRL] = (double)nctrl; B[B_NCMD] = (double)ncmd;
    return (int)done;
}
