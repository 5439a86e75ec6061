/* sp_step_nl against closed forms: event location (a mass coasting to rest under Coulomb
 * and viscous friction, a shaft closing its gap behind a speed source), mode switching
 * (stick, break-away, contact made and lost), a mode that never switches against the
 * linear kernel with the constant torque added, the event bound, and validation. */
#include <math.h>

#include "../check.h"
#include "sixpole/emu.h"
#include "sixpole/sixpole.h"

#if SP_REAL_IS_FLOAT
#define REL 2e-5
#else
#define REL 1e-10
#endif

#define TWO_PI 6.283185307179586
#define STEP 1e-3
#define MAX_N 2
#define MAX_K 2

static sp_real_t storage[SP_NL_COEFF_LEN(MAX_N, MAX_K, SP_NL_MAX_LEVELS)];
static double work[SP_NL_WORK_LEN(MAX_N)];

static int init(sp_nl_t *nl, const sp_component_t *c, int n, int angles, double step_s)
{
    const sp_chain_t chain = {c, n, angles};
    const size_t len = sp_nl_coeff_len(&chain, step_s, work, SP_NL_WORK_LEN(MAX_N));
    CHECK(len > 0 && len <= sizeof storage / sizeof storage[0]);
    sp_diag_t diag;
    const sp_status_t status = sp_nl_init(nl, &chain, step_s, storage,
                                          sizeof storage / sizeof storage[0], work,
                                          SP_NL_WORK_LEN(MAX_N), &diag);
    CHECK(status == SP_OK);
    return status;
}

static double angle_of(const sp_real_t *x, int n, int i)
{
    return TWO_PI * ((double)x[SP_X_TURNS(n, i)] + (double)x[SP_X_FRACTION(n, i)]);
}

/* A free mass coasting from w0 under Coulomb friction Mf and viscous friction d stops at
 * t* = (I / d) ln(1 + d w0 / Mf), where its angle is the closed form below; it stays at
 * rest (speed exactly 0) below stiction. The angle at rest checks the event's time. */
static void test_coast_to_rest(void)
{
    const double inertia = 0.012;
    const double d = 0.02;
    const double mf = 0.05;
    const double w0 = 3.0;
    const sp_component_t c[1] = {{inertia, 0.0, 0.0, d, 0.0, 0, 0.0, mf, 0.08}};
    sp_nl_t nl;
    if (init(&nl, c, 1, 1, STEP) != SP_OK) {
        return;
    }
    const double tau_c = inertia / d;
    const double t_stop = tau_c * log1p(d * w0 / mf);
    const double decay = 1.0 - exp(-t_stop / tau_c);
    /* theta(t) = (w0 + Mf/d) tau_c (1 - e^{-t/tau_c}) - (Mf/d) t */
    const double theta_want = (w0 + mf / d) * tau_c * decay - (mf / d) * t_stop;
    sp_real_t x[SP_STATE_LEN(1)] = {0};
    sp_real_t u[SP_NU(1)] = {0};
    sp_real_t y[SP_NY(1)];
    x[0] = (sp_real_t)w0;
    const long stop_step = (long)floor(t_stop / STEP);
    int events = 0;
    for (long k = 0; k <= stop_step + 50; ++k) {
        const int r = sp_step_nl(&nl, x, u, y);
        events += r;
        if (k < stop_step) {
            const double t = (double)(k + 1) * STEP;
            const double w_want = (w0 + mf / d) * exp(-t / tau_c) - mf / d;
            CHECK_CLOSE(x[0], w_want, REL * w0 + 1e-12);
            CHECK(r == 0);
        } else {
            CHECK(!(x[0] > (sp_real_t)0) && !(x[0] < (sp_real_t)0));
        }
    }
    CHECK(events == 1);
    CHECK_CLOSE(angle_of(x, 1, 1), theta_want, REL * theta_want);
}

/* A mass behind a shaft with a gap, driven at constant w0 from rest in the middle of the
 * gap: the gap closes at t_c = h / w0 exactly, the moment is 0 before and afterwards
 * follows the damped spring, q(s) = w0 e^{-zeta s} sin(wd s) / wd past contact (q the
 * twist beyond the half gap) until the twist's rate turns and contact is lost again. */
static void test_gap_closes(void)
{
    const double inertia = 0.03;
    const double c = 850.0;
    const double b = 0.35;
    const double gap = 0.02;
    const double v = 1.3;
    const sp_component_t comp[1] = {{inertia, c, b, 0.0, 0.0, 0, gap, 0.0, 0.0}};
    sp_nl_t nl;
    if (init(&nl, comp, 1, 0, STEP) != SP_OK) {
        return;
    }
    const double tc = 0.5 * gap / v;
    const double zeta = 0.5 * b / inertia;
    const double wd = sqrt(c / inertia - zeta * zeta);
    sp_real_t x[SP_STATE_LEN(1)] = {0};
    sp_real_t u[SP_NU(1)] = {0, (sp_real_t)v};
    sp_real_t y[SP_NY(1)];
    int checked = 0;
    for (int k = 0; k < 40; ++k) {
        const double t = (double)k * STEP;
        (void)sp_step_nl(&nl, x, u, y);
        if (t < tc) {
            CHECK(!(y[SP_Y_SHAFT(1, 1)] > (sp_real_t)0) && !(y[SP_Y_SHAFT(1, 1)] < (sp_real_t)0));
            CHECK_CLOSE(y[SP_Y_SPEED(1, 1)], 0.0, 1e-300);
            continue;
        }
        const double s = t - tc;
        if (wd * s > 3.14159265358979) {
            break;
        }
        const double q = v * exp(-zeta * s) * sin(wd * s) / wd;
        const double qd = v * exp(-zeta * s) * (cos(wd * s) - zeta * sin(wd * s) / wd);
        if (!(qd > 0.0) && !(q > 0.0)) {
            break;
        }
        CHECK_CLOSE(y[SP_Y_ELASTIC(1, 1)], c * q, REL * c * v / wd);
        CHECK_CLOSE(y[SP_Y_SHAFT(1, 1)], c * q + b * qd, REL * c * v / wd);
        CHECK_CLOSE(y[SP_Y_SPEED(1, 1)], v - qd, REL * v);
        ++checked;
    }
    CHECK(checked > 5);
}

/* A mass held below stiction never moves, and breaks away in the step the torque passes
 * Ms; from there it accelerates at (tau - Mf) / I in closed form. */
static void test_stiction_hold(void)
{
    const double inertia = 0.012;
    const double mf = 0.1;
    const double ms = 0.2;
    const sp_component_t c[1] = {{inertia, 0.0, 0.0, 0.0, 0.0, 0, 0.0, mf, ms}};
    sp_nl_t nl;
    if (init(&nl, c, 1, 0, STEP) != SP_OK) {
        return;
    }
    sp_real_t x[SP_STATE_LEN(1)] = {0};
    sp_real_t u[SP_NU(1)] = {0};
    sp_real_t y[SP_NY(1)];
    for (int k = 0; k < 200; ++k) {
        u[0] = (sp_real_t)(ms * (k % 2 ? 1.0 : -1.0));  /* exactly Ms still holds */
        CHECK(sp_step_nl(&nl, x, u, y) == 0);
        CHECK(!(x[0] > (sp_real_t)0) && !(x[0] < (sp_real_t)0));
    }
    const double tau = 0.21;
    u[0] = (sp_real_t)tau;
    CHECK(sp_step_nl(&nl, x, u, y) == 1);
    CHECK(!(y[0] > (sp_real_t)0) && !(y[0] < (sp_real_t)0));
    for (int k = 1; k < 20; ++k) {
        CHECK(sp_step_nl(&nl, x, u, y) == 0);
        CHECK_CLOSE(y[0], (tau - mf) / inertia * k * STEP, REL * 1.0);
    }
    /* Reversed below -Ms: it decelerates, sticks at rest (|tau| = 0.15 lies between Mf
     * and Ms), and stays there. */
    u[0] = (sp_real_t)-0.15;
    int stuck_at = -1;
    for (int k = 0; k < 200; ++k) {
        (void)sp_step_nl(&nl, x, u, y);
        if (stuck_at < 0 && !(x[0] > (sp_real_t)0) && !(x[0] < (sp_real_t)0)) {
            stuck_at = k;
        }
        if (stuck_at >= 0) {
            CHECK(!(x[0] > (sp_real_t)0) && !(x[0] < (sp_real_t)0));
        }
    }
    /* w = 20 ms (tau - Mf)/I, decelerating at (0.15 + Mf)/I: stops after 0.0088 s. */
    CHECK(stuck_at == 8);
}

/* Two masses, friction on the motor sliding forward all the time: the same as the
 * linear kernel with -Mf added to the motor's torque. */
static void test_sliding_is_linear(void)
{
    const sp_component_t c[2] = {{0.012, 0.0, 0.0, 0.002, 0.0, 0, 0.0, 0.05, 0.0},
                                 {0.030, 850.0, 0.35, 0.01, 0.0, 0, 0.0, 0.0, 0.0}};
    const sp_component_t lin[2] = {{0.012, 0.0, 0.0, 0.002, 0.0, 0, 0.0, 0.0, 0.0},
                                   {0.030, 850.0, 0.35, 0.01, 0.0, 0, 0.0, 0.0, 0.0}};
    sp_nl_t nl;
    if (init(&nl, c, 2, 1, STEP) != SP_OK) {
        return;
    }
    static sp_real_t coeff[SP_COEFF_LEN(2)];
    static double pwork[SP_WORK_LEN(2)];
    const sp_chain_t chain = {lin, 2, 1};
    sp_plant_t p;
    CHECK(sp_plant_init(&p, &chain, STEP, sp_method_zoh, coeff, SP_COEFF_LEN(2), pwork,
                        SP_WORK_LEN(2), NULL) == SP_OK);
    sp_real_t x[SP_STATE_LEN(2)] = {0};
    sp_real_t xl[SP_STATE_LEN(2)] = {0};
    sp_real_t u[SP_NU(2)] = {(sp_real_t)1.0, 0, 0};
    sp_real_t ul[SP_NU(2)] = {(sp_real_t)(1.0 - 0.05), 0, 0};
    sp_real_t y[SP_NY(2)];
    sp_real_t yl[SP_NY(2)];
    x[0] = xl[0] = x[1] = xl[1] = (sp_real_t)5.0;
    for (int k = 0; k < 500; ++k) {
        CHECK(sp_step_nl(&nl, x, u, y) == 0);
        sp_step(&p, xl, ul, yl);
        for (int j = 0; j < SP_NY(2); ++j) {
            CHECK_CLOSE(y[j], yl[j], REL * (1.0 + fabs((double)yl[j])));
        }
    }
}

/* A rattling shaft: a tiny gap and a stiff spring driven hard makes more events than a
 * step handles; the step says so, and stays finite. */
static void test_event_bound(void)
{
    const sp_component_t c[2] = {{0.012, 0.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0},
                                 {0.030, 850.0, 0.0, 0.0, 0.0, 0, 1e-4, 0.0, 0.0}};
    sp_nl_t nl;
    if (init(&nl, c, 2, 0, 0.02) != SP_OK) {
        return;
    }
    sp_real_t x[SP_STATE_LEN(2)] = {0};
    sp_real_t u[SP_NU(2)] = {0, 0, 0};
    sp_real_t y[SP_NY(2)];
    x[0] = (sp_real_t)5.0;
    int capped = 0;
    int most = 0;
    for (int k = 0; k < 50; ++k) {
        const int r = sp_step_nl(&nl, x, u, y);
        CHECK(r >= 0 && r <= SP_NL_CAPPED);
        capped += r == SP_NL_CAPPED;
        most = r > most ? r : most;
        CHECK(isfinite((double)x[0]) && isfinite((double)x[1]));
    }
    CHECK(capped > 0);
    CHECK(most == SP_NL_CAPPED);
}

static void test_validation(void)
{
    sp_diag_t diag = {0, sp_param_none};
    sp_component_t c = {0.01, 10.0, 0.0, 0.0, 0.0, 0, -0.1, 0.0, 0.0};
    CHECK(sp_component_validate(&c, &diag) == SP_ERR_PARAMETER && diag.param == sp_param_backlash);
    c.backlash_rad = 0.1;
    c.stiffness_nm_rad = 0.0;
    CHECK(sp_component_validate(&c, &diag) == SP_ERR_PARAMETER && diag.param == sp_param_backlash);
    c.stiffness_nm_rad = 10.0;
    c.coulomb_nm = -1.0;
    CHECK(sp_component_validate(&c, &diag) == SP_ERR_PARAMETER && diag.param == sp_param_coulomb);
    c.coulomb_nm = 0.5;
    c.stiction_nm = 0.4;
    CHECK(sp_component_validate(&c, &diag) == SP_ERR_PARAMETER && diag.param == sp_param_stiction);
    c.stiction_nm = 0.5;
    CHECK(sp_component_validate(&c, &diag) == SP_OK);
    c.stiction_nm = 0.0;
    CHECK(sp_component_validate(&c, &diag) == SP_OK);
    /* No element, too many (three masses with backlash and friction: six). */
    const sp_component_t lin[1] = {{0.01, 0.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0}};
    const sp_chain_t none = {lin, 1, 0};
    sp_nl_t nl;
    CHECK(sp_nl_init(&nl, &none, STEP, storage, sizeof storage / sizeof storage[0], work,
                     SP_NL_WORK_LEN(MAX_N), &diag) == SP_ERR_PARAMETER);
    CHECK(sp_nl_coeff_len(&none, STEP, work, SP_NL_WORK_LEN(MAX_N)) == 0);
    const sp_component_t many[3] = {{0.01, 0.0, 0.0, 0.0, 0.0, 0, 0.0, 0.1, 0.0},
                                    {0.01, 5.0, 0.0, 0.0, 0.0, 0, 0.1, 0.1, 0.0},
                                    {0.01, 5.0, 0.0, 0.0, 0.0, 0, 0.1, 0.1, 0.0}};
    const sp_chain_t over = {many, 3, 0};
    CHECK(sp_nl_elements(&over) == 5);
    CHECK(sp_nl_init(&nl, &over, STEP, storage, sizeof storage / sizeof storage[0], work,
                     SP_NL_WORK_LEN(MAX_N), &diag) == SP_ERR_PARAMETER);
    CHECK(diag.mass == 3 && diag.param == sp_param_backlash);
    CHECK(sp_nl_init(&nl, &over, STEP, NULL, 0, work, SP_NL_WORK_LEN(MAX_N), &diag) ==
          SP_ERR_ARGUMENT);
    CHECK(sp_nl_init(&nl, &over, -1.0, storage, 1, work, 1, &diag) == SP_ERR_STEP);
    CHECK(diag.param == sp_param_step);
}

/* The emulator core with sp_emu_use_nonlinear steps the plant by sp_step_nl: its
 * outputs after torque commands over CAN are those of sp_step_nl with the same inputs,
 * bit for bit; without it, those of sp_step. */
static void test_emulator(void)
{
    const sp_component_t c[2] = {{0.012, 0.0, 0.0, 0.002, 0.0, 0, 0.0, 0.0, 0.0},
                                 {0.030, 850.0, 0.35, 0.01, 0.0, 0, 0.02, 0.05, 0.08}};
    sp_nl_t nl;
    if (init(&nl, c, 2, 0, STEP) != SP_OK) {
        return;
    }
    static sp_real_t coeff[SP_COEFF_LEN(2)];
    static double pwork[SP_WORK_LEN(2)];
    const sp_chain_t chain = {c, 2, 0};
    sp_plant_t p;
    CHECK(sp_plant_init(&p, &chain, STEP, sp_method_zoh, coeff, SP_COEFF_LEN(2), pwork,
                        SP_WORK_LEN(2), NULL) == SP_OK);
    static sp_emu_t emu;
    sp_emu_config_t cfg;
    sp_emu_config_default(&cfg);
    cfg.watchdog_timeout_s = 0.0;
    sp_real_t xe[SP_STATE_LEN(2)];
    CHECK(sp_emu_init(&emu, &p, &cfg, xe, SP_STATE_LEN(2), NULL) == SP_OK);
    sp_nl_t other = nl;
    other.n_masses = 1;
    CHECK(sp_emu_use_nonlinear(&emu, &other) == SP_ERR_ARGUMENT);
    CHECK(sp_emu_use_nonlinear(&emu, &nl) == SP_OK);
    sp_real_t x[SP_STATE_LEN(2)] = {0};
    sp_real_t u[SP_NU(2)] = {0, 0, 0};
    sp_real_t y[SP_NY(2)];
    sp_can_frame_t frames[SP_EMU_MAX_FRAMES(2)];
    int events = 0;
    for (int k = 0; k < 600; ++k) {
        const double tau = k < 200 ? 0.5 : (k < 400 ? -0.5 : 0.0);
        sp_can_frame_t f;
        CHECK(sp_emu_encode_torque(&cfg, 1, tau, (uint8_t)k, &f) == SP_OK);
        CHECK(sp_emu_receive(&emu, &f) == sp_rx_motor);
        (void)sp_emu_step(&emu, frames, SP_EMU_MAX_FRAMES(2));
        u[0] = emu.u[0];
        events += sp_step_nl(&nl, x, u, y);
        for (int j = 0; j < SP_NY(2); ++j) {
            CHECK(!(emu.y[j] > y[j]) && !(emu.y[j] < y[j]));
        }
    }
    CHECK(events > 4);
    CHECK(emu.nl_capped == 0u);
}

int main(void)
{
    test_emulator();
    test_coast_to_rest();
    test_gap_closes();
    test_stiction_hold();
    test_sliding_is_linear();
    test_event_bound();
    test_validation();
    return check_report("nonlinear");
}
