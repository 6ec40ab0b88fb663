/* Compiled plant step of SnakePlant.fmu: the same equations as model.py and ground.py, in C.
 *
 * The numpy model (model.py: SnakeModel._accelerations, SnakeModel.step, OutputMap.fill;
 * ground.py: ViscousGround, GroundContact) is the reference; kernel.py packs its constant
 * matrices and ground settings into one array of doubles (layout below) and calls
 * snake_step and snake_outputs through ctypes. tests/plant_fmu/test_kernel.py checks the accelerations, the
 * steps and the outputs against the numpy model to 1e-12 relative.
 *
 * Equations (Saito, Fukaya and Iwasaki, IEEE CSM 22(1), 2002, as numbered in the paper the
 * project reproduces):
 *   F theta_ddot + C theta_dot^2 = D^T u + tau + Fcal^T f      (eq. 4)
 *   m w_ddot = sum f                                             (eq. 5)
 * with F_ij = J_i delta_ij + H_ij cos(theta_i - theta_j), C_ij = H_ij sin(theta_i - theta_j);
 * written in the complex plane as in model.py. Ground: viscous eq. (1)-(3); Coulomb after
 * Liljeback et al., Snake Robots (Springer 2013), ch. 2; pegs as a Hunt-Crossley penalty
 * contact (see ground.py). RK4 with the torques held over the step.
 *
 * O(n) in the number of links. model.py forms the dense N = M^-1 D^T W A L, H = L A^T W A L
 * with W = T^-1, T = D M^-1 D^T, and solves the dense F; here nothing n x n is formed:
 *  - T is tridiagonal ((n-1) x (n-1): T_ii = 1/m_i + 1/m_i+1, T_i,i+1 = -1/m_i+1), factorised
 *    once per call as L D L^T, so N x, N^T f - H x and N e are a few O(n) sweeps;
 *  - F = J + S H S + C H C = J + U blockdiag(W, W) U^T with U = [S L A^T, C L A^T], and by the
 *    Woodbury identity F^-1 g = J^-1 g - J^-1 U K^-1 U^T J^-1 g, K = blockdiag(T, T) +
 *    U^T J^-1 U. K (2(n-1) square, symmetric positive definite) is block tridiagonal in
 *    2 x 2 blocks once the sine and cosine parts of each joint are taken together: it is the
 *    system of the joint constraint forces of a Newton-Euler formulation. Block L D L^T.
 * Same equations, another order of operations: the tests hold it to the dense numpy model
 * within 1e-12 relative.
 *
 * Packed parameters (doubles), with n links, K patches, P pegs:
 *   [0] n  [1] K  [2] P  [3] flags (1 viscous, 2 coulomb, 4 positions used)
 *   [4] mass  [5] v_eps  [6] g  [7] transition  [8] contact_k  [9] contact_d  [10] contact_mu
 *   [11 ..] J (n), m (n), l (n), 1/m (n), 1/J (n), l^2/J (n),
 *           base coefficients c_t, c_n, mu_t, mu_n (4 x n),
 *           patches x0 x1 y0 y1 c_t c_n mu_t mu_n (K x 8), pegs x y reach (P x 3)
 * Output offsets (ints): theta, theta_dot, phi, phi_dot, xi, w_x, w_y, w_x_dot, w_y_dot, v,
 *   x, y, power, contact_force_x, contact_force_y, contact_count (-1: not an output).
 */
#include <math.h>
#include <stddef.h>
#include <string.h>

#define HEADER 11
#define FLAG_VISCOUS 1
#define FLAG_COULOMB 2
#define FLAG_POSITIONS 4

typedef struct {
    int n, K, P, flags;
    double mass, v_eps, g, transition, k, d, mu_c;
    const double *J, *m, *l, *im, *iJ, *l2J, *base, *patches, *pegs;
    double *tp, *tl;     /* L D L^T of T: inverse pivots (n-1), multipliers (n-2); t_factor */
} model_t;

static void unpack(const double *p, model_t *s)
{
    s->n = (int)p[0]; s->K = (int)p[1]; s->P = (int)p[2]; s->flags = (int)p[3];
    s->mass = p[4]; s->v_eps = p[5]; s->g = p[6]; s->transition = p[7];
    s->k = p[8]; s->d = p[9]; s->mu_c = p[10];
    const int n = s->n;
    s->J = p + HEADER;
    s->m = s->J + n;
    s->l = s->m + n;
    s->im = s->l + n;
    s->iJ = s->im + n;
    s->l2J = s->iJ + n;
    s->base = s->l2J + n;
    s->patches = s->base + 4 * n;
    s->pegs = s->patches + 8 * s->K;
}

/* doubles of scratch space: T's factors (2n), 14 vectors of n, K's factors (7n), 6 states */
#define RHS_WORK(n) (23 * (n))
int snake_work_size(int n) { return RHS_WORK(n) + 6 * (2 * n + 4); }

/* T = D M^-1 D^T = L D L^T into s->tp (inverse pivots), s->tl (multipliers) */
static void t_factor(model_t *s)
{
    const int k = s->n - 1;
    const double *im = s->im;
    double pivot = im[0] + im[1];
    s->tp[0] = 1.0 / pivot;
    for (int i = 1; i < k; ++i) {
        const double off = -im[i];                           /* T_{i-1,i} */
        s->tl[i - 1] = off * s->tp[i - 1];
        pivot = im[i] + im[i + 1] - s->tl[i - 1] * off;
        s->tp[i] = 1.0 / pivot;
    }
}

/* x <- T^-1 x for the pair (x, y) of (n-1)-vectors */
static void t_solve(const model_t *s, double *x, double *y)
{
    const int k = s->n - 1;
    for (int i = 1; i < k; ++i) { x[i] -= s->tl[i - 1] * x[i - 1]; y[i] -= s->tl[i - 1] * y[i - 1]; }
    for (int i = 0; i < k; ++i) { x[i] *= s->tp[i]; y[i] *= s->tp[i]; }
    for (int i = k - 2; i >= 0; --i) { x[i] -= s->tl[i] * x[i + 1]; y[i] -= s->tl[i] * y[i + 1]; }
}

/* (ox, oy) = N (x, y), N = M^-1 D^T T^-1 A L; bx, by: n-1 doubles each; o may be x */
static void apply_N(const model_t *s, const double *x, const double *y, double *ox, double *oy,
                    double *bx, double *by)
{
    const int n = s->n, k = n - 1;
    const double *l = s->l, *im = s->im;
    for (int i = 0; i < k; ++i) {                            /* A L x */
        bx[i] = l[i] * x[i] + l[i + 1] * x[i + 1];
        by[i] = l[i] * y[i] + l[i + 1] * y[i + 1];
    }
    t_solve(s, bx, by);
    for (int j = 0; j < n; ++j) {                            /* M^-1 D^T b */
        const double px = (j < k ? bx[j] : 0.0) - (j > 0 ? bx[j - 1] : 0.0);
        const double py = (j < k ? by[j] : 0.0) - (j > 0 ? by[j - 1] : 0.0);
        ox[j] = px * im[j];
        oy[j] = py * im[j];
    }
}

/* F x = g by the Woodbury identity and block L D L^T of K (header); x into g. 0 unless every
 * pivot block is positive definite. kf: 7 (n-1) doubles. */
static int f_solve(const model_t *s, const double *c, const double *sn, double *g, double *kf,
                   double *zs, double *zc)
{
    const int n = s->n, k = n - 1;
    const double *l = s->l, *im = s->im, *iJ = s->iJ, *l2J = s->l2J;
    double *Di = kf, *Lb = kf + 3 * k;                       /* D_i^-1 (a, b, d), L_i (4) */
    for (int j = 0; j < n; ++j) g[j] *= iJ[j];               /* y = J^-1 g */
    for (int i = 0; i < k; ++i) {                            /* r = U^T y */
        zs[i] = l[i] * sn[i] * g[i] + l[i + 1] * sn[i + 1] * g[i + 1];
        zc[i] = l[i] * c[i] * g[i] + l[i + 1] * c[i + 1] * g[i + 1];
    }
    double pa = 0.0, pb = 0.0, pd = 0.0;                     /* L_{i-1} K_{i-1,i}, symmetric */
    for (int i = 0; i < k; ++i) {
        const double ls0 = l2J[i], ls1 = l2J[i + 1];
        const double t = im[i] + im[i + 1];
        const double a = t + ls0 * sn[i] * sn[i] + ls1 * sn[i + 1] * sn[i + 1] - pa;
        const double b = ls0 * sn[i] * c[i] + ls1 * sn[i + 1] * c[i + 1] - pb;
        const double d = t + ls0 * c[i] * c[i] + ls1 * c[i + 1] * c[i + 1] - pd;
        const double det = a * d - b * b;
        if (!(a > 0.0 && det > 0.0)) return 0;
        double *inv = Di + 3 * i;
        const double r = 1.0 / det;
        inv[0] = d * r; inv[1] = -b * r; inv[2] = a * r;
        if (i + 1 < k) {                                     /* K_{i,i+1} = [[oa, ob], [ob, od]] */
            const double off = -im[i + 1];
            const double oa = off + ls1 * sn[i + 1] * sn[i + 1], ob = ls1 * sn[i + 1] * c[i + 1],
                         od = off + ls1 * c[i + 1] * c[i + 1];
            double *L = Lb + 4 * i;                          /* L_i = K_{i+1,i} D_i^-1 */
            L[0] = oa * inv[0] + ob * inv[1]; L[1] = oa * inv[1] + ob * inv[2];
            L[2] = ob * inv[0] + od * inv[1]; L[3] = ob * inv[1] + od * inv[2];
            pa = L[0] * oa + L[1] * ob; pb = L[0] * ob + L[1] * od; pd = L[2] * ob + L[3] * od;
        }
    }
    for (int i = 1; i < k; ++i) {                            /* forward: z_i -= L_{i-1} z_{i-1} */
        const double *L = Lb + 4 * (i - 1);
        zs[i] -= L[0] * zs[i - 1] + L[1] * zc[i - 1];
        zc[i] -= L[2] * zs[i - 1] + L[3] * zc[i - 1];
    }
    for (int i = 0; i < k; ++i) {                            /* z_i <- D_i^-1 z_i */
        const double *inv = Di + 3 * i, a = zs[i], b = zc[i];
        zs[i] = inv[0] * a + inv[1] * b;
        zc[i] = inv[1] * a + inv[2] * b;
    }
    for (int i = k - 2; i >= 0; --i) {                       /* back: z_i -= L_i^T z_{i+1} */
        const double *L = Lb + 4 * i;
        zs[i] -= L[0] * zs[i + 1] + L[2] * zc[i + 1];
        zc[i] -= L[1] * zs[i + 1] + L[3] * zc[i + 1];
    }
    for (int j = 0; j < n; ++j) {                            /* x = y - J^-1 U z */
        const double as = (j < k ? zs[j] : 0.0) + (j > 0 ? zs[j - 1] : 0.0);
        const double ac = (j < k ? zc[j] : 0.0) + (j > 0 ? zc[j - 1] : 0.0);
        g[j] -= l[j] * (sn[j] * as + c[j] * ac) * iJ[j];
    }
    return 1;
}

/* ground.py _smooth_inside: 1 inside, 0 outside, C1 smoothstep over width across the edge */
static double smooth_inside(double u, double width)
{
    if (width == 0.0) return u >= 0.0 ? 1.0 : 0.0;
    double t = u / width + 0.5;
    t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
    return t * t * (3.0 - 2.0 * t);
}

/* GroundContact.contacts for link i: adds the pegs' force (fx, fy) and torque; returns count */
static int peg_contacts(const model_t *s, int i, double c, double sn, double px, double py,
                        double zdx, double zdy, double td, double *fx, double *fy, double *tau)
{
    int count = 0;
    const double li = s->l[i];
    for (int j = 0; j < s->P; ++j) {
        const double cx = s->pegs[3 * j], cy = s->pegs[3 * j + 1], reach = s->pegs[3 * j + 2];
        const double rx = cx - px, ry = cy - py;
        double sp = rx * c + ry * sn;                        /* Re(rel conj(e)) */
        sp = sp < -li ? -li : (sp > li ? li : sp);
        const double gx = (px + sp * c) - cx, gy = (py + sp * sn) - cy;
        const double dist = hypot(gx, gy);
        if (!(dist < reach)) continue;
        ++count;
        const double inv = dist > 1e-12 ? dist : 1e-12;
        const double nx = gx / inv, ny = gy / inv;
        const double a = sp * td;                            /* q_dot = z_dot + s td (i e) */
        const double qx = zdx + a * (-sn), qy = zdy + a * c;
        const double delta = reach - dist;
        double normal = s->k * delta * (1.0 - s->d * (qx * nx + qy * ny));
        normal = normal > 0.0 ? normal : 0.0;
        const double slip = qx * (-ny) + qy * nx;            /* Re(q_dot conj(i nu)) */
        const double ft = s->mu_c * normal * tanh(slip / s->v_eps);
        const double Fx = normal * nx - ft * (-ny), Fy = normal * ny - ft * nx;
        *fx += Fx; *fy += Fy;
        *tau += sp * (c * Fy - sn * Fx);                     /* s Im(conj(e) F) */
    }
    return count;
}

/* Ground forces f (world frame) and torques tau on every link: ViscousGround / GroundContact */
static void ground_forces(const model_t *s, const double *c, const double *sn, const double *vt,
                          const double *vn, const double *td, const double *zx, const double *zy,
                          double *fx, double *fy, double *tau)
{
    const int n = s->n;
    for (int i = 0; i < n; ++i) {
        double ct = s->base[i], cn = s->base[n + i], mt = s->base[2 * n + i], mn = s->base[3 * n + i];
        for (int k = 0; k < s->K; ++k) {                     /* GroundContact.coefficients */
            const double *pt = s->patches + 8 * k;
            const double ux = fmin(zx[i] - pt[0], pt[1] - zx[i]);
            const double uy = fmin(zy[i] - pt[2], pt[3] - zy[i]);
            const double w = smooth_inside(ux, s->transition) * smooth_inside(uy, s->transition);
            ct += w * (pt[4] - ct); cn += w * (pt[5] - cn);
            mt += w * (pt[6] - mt); mn += w * (pt[7] - mn);
        }
        double ft = 0.0, fn = 0.0, t = 0.0;
        if (s->flags & FLAG_VISCOUS) {                       /* eq. (1)-(3) */
            ft = -(ct * s->m[i]) * vt[i];
            fn = -(cn * s->m[i]) * vn[i];
            t = -(cn * s->J[i]) * td[i];
        }
        if (s->flags & FLAG_COULOMB) {
            const double mg = s->m[i] * s->g;
            ft += -(mt * mg) * tanh(vt[i] / s->v_eps);
            fn += -(mn * mg) * tanh(vn[i] / s->v_eps);
        }
        fx[i] = c[i] * ft - sn[i] * fn;                      /* e (f_t + i f_n) */
        fy[i] = sn[i] * ft + c[i] * fn;
        tau[i] = t;
        if (s->P > 0) {
            double px = 0.0, py = 0.0, pt = 0.0;
            /* contacts see z_dot as e v, as GroundContact.forces passes it */
            const double zdx = c[i] * vt[i] - sn[i] * vn[i], zdy = sn[i] * vt[i] + c[i] * vn[i];
            peg_contacts(s, i, c[i], sn[i], zx[i], zy[i], zdx, zdy, td[i], &px, &py, &pt);
            fx[i] += px; fy[i] += py; tau[i] += pt;
        }
    }
}

/* SnakeModel.rhs: dq/dt at torques u; 0 if the mass matrix could not be factorised.
 * s->tp, s->tl hold T's factors (t_factor). */
static int rhs(const model_t *s, const double *q, const double *u, double *out, double *work)
{
    const int n = s->n, k = n - 1;
    double *c = work + 2 * n, *sn = c + n, *ax = sn + n, *ay = ax + n, *vt = ay + n,
           *vn = vt + n, *zx = vn + n, *zy = zx + n, *fx = zy + n, *fy = fx + n, *tau = fy + n,
           *g = tau + n, *bx = g + n, *by = bx + n, *kf = by + n;
    const double *theta = q, *td = q + n, *w = q + 2 * n, *wd = q + 2 * n + 2;
    const double *l = s->l, *im = s->im;
    for (int i = 0; i < n; ++i) {
        c[i] = cos(theta[i]); sn[i] = sin(theta[i]);
        ax[i] = c[i] * td[i]; ay[i] = sn[i] * td[i];        /* e theta_dot */
    }
    apply_N(s, ax, ay, ax, ay, bx, by);                      /* N (e theta_dot) */
    if (s->flags & FLAG_POSITIONS) {                         /* else the ground needs no z */
        apply_N(s, c, sn, zx, zy, bx, by);                   /* N e */
        for (int i = 0; i < n; ++i) { zx[i] = w[0] - zx[i]; zy[i] = w[1] - zy[i]; }   /* z = w - N e */
    }
    for (int i = 0; i < n; ++i) {
        const double zdx = wd[0] + ay[i], zdy = wd[1] - ax[i];  /* z_dot = w_dot - i N (e td) */
        vt[i] = c[i] * zdx + sn[i] * zdy;                    /* conj(e) z_dot */
        vn[i] = c[i] * zdy - sn[i] * zdx;
    }
    ground_forces(s, c, sn, vt, vn, td, zx, zy, fx, fy, tau);
    double sfx = 0.0, sfy = 0.0;
    for (int i = 0; i < k; ++i) {                            /* D M^-1 f - A L (e td^2) */
        const double t0 = l[i] * td[i] * td[i], t1 = l[i + 1] * td[i + 1] * td[i + 1];
        bx[i] = fx[i] * im[i] - fx[i + 1] * im[i + 1] - (t0 * c[i] + t1 * c[i + 1]);
        by[i] = fy[i] * im[i] - fy[i + 1] * im[i + 1] - (t0 * sn[i] + t1 * sn[i + 1]);
    }
    t_solve(s, bx, by);
    for (int i = 0; i < n; ++i) {                            /* X = N^T f - H (e td^2) = L A^T b */
        const double Xx = l[i] * ((i < k ? bx[i] : 0.0) + (i > 0 ? bx[i - 1] : 0.0));
        const double Xy = l[i] * ((i < k ? by[i] : 0.0) + (i > 0 ? by[i - 1] : 0.0));
        g[i] = -(c[i] * Xy - sn[i] * Xx) + tau[i];           /* -Im(conj(e) X) + tau */
        if (i < k) g[i] += u[i];                             /* D^T u */
        if (i > 0) g[i] -= u[i - 1];
        sfx += fx[i]; sfy += fy[i];
    }
    if (!f_solve(s, c, sn, g, kf, bx, by)) return 0;
    for (int i = 0; i < n; ++i) { out[i] = td[i]; out[n + i] = g[i]; }
    out[2 * n] = wd[0]; out[2 * n + 1] = wd[1];
    out[2 * n + 2] = sfx / s->mass; out[2 * n + 3] = sfy / s->mass;   /* eq. (5) */
    return 1;
}

/* the model of params, with T's factors in the first 2n doubles of work */
static void prepare(const double *params, double *work, model_t *s)
{
    unpack(params, s);
    s->tp = work;
    s->tl = work + s->n;
    t_factor(s);
}

/* dq/dt (exported for the tests) */
int snake_rhs(const double *params, const double *q, const double *u, double *out, double *work)
{
    model_t s;
    prepare(params, work, &s);
    return rhs(&s, q, u, out, work);
}

/* OutputMap.fill: every output at (q, u) into y at the offsets of the output layout */
static void outputs(const model_t *s, const double *q, const double *u, const int *at, double *y)
{
    const int n = s->n;
    const double *theta = q, *td = q + n;
    double mean = 0.0, power = 0.0, c[n], sn[n], nx[n], ny[n], bx[n], by[n];
    for (int i = 0; i < n; ++i) {
        y[at[0] + i] = theta[i];
        y[at[1] + i] = td[i];
        mean += theta[i] / n;
        c[i] = cos(theta[i]);
        sn[i] = sin(theta[i]);
    }
    for (int i = 0; i < n - 1; ++i) {
        y[at[2] + i] = theta[i] - theta[i + 1];
        y[at[3] + i] = td[i] - td[i + 1];
        power += u[i] * (td[i] - td[i + 1]);
    }
    y[at[4]] = mean;
    for (int k = 0; k < 4; ++k) y[at[5 + k]] = q[2 * n + k];
    y[at[9]] = q[2 * n + 2] * cos(mean) + q[2 * n + 3] * sin(mean);
    apply_N(s, c, sn, nx, ny, bx, by);                       /* link centres z = w - N e */
    for (int i = 0; i < n; ++i) {
        y[at[10] + i] = q[2 * n] - nx[i];
        y[at[11] + i] = q[2 * n + 1] - ny[i];
    }
    y[at[12]] = power;
    if (at[13] >= 0) {
        double fx = 0.0, fy = 0.0, tau = 0.0;
        int count = 0;
        if (s->P > 0) {                                      /* N (e theta_dot) */
            for (int i = 0; i < n; ++i) { nx[i] = c[i] * td[i]; ny[i] = sn[i] * td[i]; }
            apply_N(s, nx, ny, nx, ny, bx, by);
        }
        for (int i = 0; s->P > 0 && i < n; ++i) {            /* SnakeModel.contact_state */
            const double zdx = q[2 * n + 2] + ny[i], zdy = q[2 * n + 3] - nx[i];
            count += peg_contacts(s, i, c[i], sn[i], y[at[10] + i], y[at[11] + i], zdx, zdy,
                                  td[i], &fx, &fy, &tau);
        }
        y[at[13]] = fx; y[at[14]] = fy; y[at[15]] = count;
    }
}

/* SnakeModel.step: substeps classical RK4 steps of h / substeps, u held (zero-order hold),
 * from q into q_next. Returns 1 if q_next is finite; 0 if it is not, or if the mass matrix
 * lost positive definiteness on the way (q_next is then NaN). */
int snake_step(const double *params, const double *q, const double *u, double h, int substeps,
               double *q_next, double *work)
{
    model_t s;
    prepare(params, work, &s);
    const int n = s.n, size = 2 * n + 4;
    double *k1 = work + RHS_WORK(n), *k2 = k1 + size, *k3 = k2 + size, *k4 = k3 + size,
           *tmp = k4 + size;
    const double dt = h / substeps;
    memmove(q_next, q, sizeof(double) * size);
    for (int step = 0; step < substeps; ++step) {
        int ok = rhs(&s, q_next, u, k1, work);
        for (int i = 0; ok && i < size; ++i) tmp[i] = q_next[i] + 0.5 * dt * k1[i];
        ok = ok && rhs(&s, tmp, u, k2, work);
        for (int i = 0; ok && i < size; ++i) tmp[i] = q_next[i] + 0.5 * dt * k2[i];
        ok = ok && rhs(&s, tmp, u, k3, work);
        for (int i = 0; ok && i < size; ++i) tmp[i] = q_next[i] + dt * k3[i];
        ok = ok && rhs(&s, tmp, u, k4, work);
        if (!ok) {
            for (int i = 0; i < size; ++i) q_next[i] = NAN;
            return 0;
        }
        for (int i = 0; i < size; ++i)
            q_next[i] = q_next[i] + (dt / 6.0) * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
    for (int i = 0; i < size; ++i)
        if (!isfinite(q_next[i])) return 0;
    return 1;
}

void snake_outputs(const double *params, const double *q, const double *u, const int *at, double *y);

/* snake_step, then, if the new state is finite, its outputs into y: the FMU's doStep */
int snake_advance(const double *params, const double *q, const double *u, double h, int substeps,
                  double *q_next, double *work, const int *at, double *y)
{
    const int finite = snake_step(params, q, u, h, substeps, q_next, work);
    if (finite) snake_outputs(params, q_next, u, at, y);
    return finite;
}

/* OutputMap.fill: every output at (q, u) into y */
void snake_outputs(const double *params, const double *q, const double *u, const int *at, double *y)
{
    model_t s;
    double factors[2 * (int)params[0]];
    prepare(params, factors, &s);
    outputs(&s, q, u, at, y);
}
