/* Compiled step of SnakeController.fmu: the equations of controller.py (HierarchicalController),
 * pid.py (PID), gait.py (gait_reference) and heading.py (PIDHeading) in C, in the same order of
 * operations. The numpy controller is the reference: kernel.py packs ControllerSettings into
 * one array of doubles and keeps the controller state in another (layouts below), and
 * tests/controller_fmu/test_kernel.py checks outputs and states against the numpy controller.
 *
 * Equations (as numbered in the paper the project reproduces, Fig. 10/11):
 *   gait (eq. 14/15 with an integrated phase Phi, dPhi/dt = omega):
 *     phi*_i = alpha sin(Phi + (i-1) beta) + gamma,  phi_dot*_i = alpha omega cos(Phi + (i-1) beta)
 *   inner loop C_phi:  u = Kp e + Ki I + Kd e_dot,  e = phi* - phi,  e_dot = phi_dot* - phi_dot
 *   speed loop C_v:    omega = omega0 + C_v(v* - v)
 *   heading loop C_xi: gamma = gamma0 - C_xi(wrap(xi* - xi))
 * with the outer PIDs' derivative a filtered backward difference (pid.py), forward Euler for
 * every integral, all signals held over the step.
 *
 * Settings (doubles): the fields of ControllerSettings in their order (enum below).
 * State (doubles): [0] phase; [1..5] speed PID and [6..10] heading PID, each: integral,
 *   filtered derivative, previous error, 1 if there is a previous error else 0, last step;
 *   [11 .. 11 + k) the inner loop's integrals.
 * Memo (doubles; what advance needs of the last evaluation): e (k), e_dot (k), e_v, e_xi, omega.
 * Output offsets (ints): u, phi_ref, omega, gamma.
 */
#include <math.h>

enum { ALPHA, BETA, OMEGA0, GAMMA0, V_REF, XI_REF, KP_PHI, KI_PHI, KD_PHI, KP_V, KI_V, KD_V,
       KP_XI, KI_XI, KD_XI, T_F, OUTER_LOOP, SETTINGS };
enum { PHASE = 0, SPEED = 1, HEADING = 6, INNER = 11 };
enum { INTEGRAL, DERIVATIVE, PREVIOUS, HAS_PREVIOUS, LAST_H };

#define PI 3.141592653589793            /* numpy.pi */
#define HEADING_SIGN (-1.0)             /* heading.py */

int controller_settings_size(void) { return SETTINGS; }

/* PID._difference_derivative */
static double difference_derivative(const double *pid, double T_f, double e)
{
    if (pid[HAS_PREVIOUS] == 0.0) return pid[DERIVATIVE];
    return (T_f * pid[DERIVATIVE] + (e - pid[PREVIOUS])) / (T_f + pid[LAST_H]);
}

/* PID.output without e_dot: Kp e + Ki I + Kd D */
static double pid_output(const double *pid, double Kp, double Ki, double Kd, double T_f, double e)
{
    return Kp * e + Ki * pid[INTEGRAL] + Kd * difference_derivative(pid, T_f, e);
}

/* PID.advance without e_dot */
static void pid_advance(double *pid, double T_f, double e, double h)
{
    pid[DERIVATIVE] = difference_derivative(pid, T_f, e);
    pid[PREVIOUS] = e;
    pid[HAS_PREVIOUS] = 1.0;
    pid[LAST_H] = h;
    pid[INTEGRAL] = pid[INTEGRAL] + e * h;
}

/* heading.py wrap_angle: (a + pi) % (2 pi) - pi, with Python's (and numpy's) floored modulo */
static double wrap_angle(double a)
{
    const double period = 2.0 * PI;
    double r = fmod(a + PI, period);
    if (r != 0.0) {
        if (r < 0.0) r += period;
    } else {
        r = 0.0;                        /* copysign(0, period) */
    }
    return r - PI;
}

/* HierarchicalController.evaluate: u, phi_ref, omega, gamma into y (offsets at); memo for
 * controller_advance */
void controller_evaluate(const double *s, const double *state, int k, const double *phi,
                         const double *phi_dot, double xi, double v, const int *at, double *y,
                         double *memo)
{
    double *e = memo, *e_dot = memo + k;
    const double e_v = s[V_REF] - v;
    double omega = s[OMEGA0], gamma = s[GAMMA0], e_xi = 0.0;
    if (s[OUTER_LOOP] != 0.0) {
        omega = s[OMEGA0] + pid_output(state + SPEED, s[KP_V], s[KI_V], s[KD_V], s[T_F], e_v);
        e_xi = wrap_angle(s[XI_REF] - xi);
        gamma = s[GAMMA0] + HEADING_SIGN * pid_output(state + HEADING, s[KP_XI], s[KI_XI],
                                                      s[KD_XI], s[T_F], e_xi);
    }
    const double rate = s[ALPHA] * omega;
    for (int i = 0; i < k; ++i) {
        const double arg = state[PHASE] + s[BETA] * (double)i;
        const double ref = s[ALPHA] * sin(arg) + gamma;
        e[i] = ref - phi[i];
        e_dot[i] = rate * cos(arg) - phi_dot[i];
        y[at[0] + i] = s[KP_PHI] * e[i] + s[KI_PHI] * state[INNER + i] + s[KD_PHI] * e_dot[i];
        y[at[1] + i] = ref;
    }
    y[at[2]] = omega;
    y[at[3]] = gamma;
    memo[2 * k] = e_v;
    memo[2 * k + 1] = e_xi;
    memo[2 * k + 2] = omega;
}

/* HierarchicalController.advance over h with the memo of the last evaluation */
void controller_advance(const double *s, double *state, int k, const double *memo, double h)
{
    for (int i = 0; i < k; ++i) state[INNER + i] = state[INNER + i] + memo[i] * h;
    if (s[OUTER_LOOP] != 0.0) {
        pid_advance(state + SPEED, s[T_F], memo[2 * k], h);
        pid_advance(state + HEADING, s[T_F], memo[2 * k + 1], h);
    }
    state[PHASE] += memo[2 * k + 2] * h;
}
