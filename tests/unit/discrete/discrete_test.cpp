// Discretisation and the fixed-step kernel against Eigen, built for both real-number
// variants (the float build checks the rounded coefficients to float accuracy):
// - sp_chain_model against the test's own A, B;
// - zoh: sp_plant_discrete against Eigen's exp([[A, B], [0, 0]] T) in long double;
// - tustin: against (I - AT/2)^-1 (I + AT/2) and (I - AT/2)^-1 T B by Eigen's LU solve;
// - sp_plant_check_poles against Eigen's EigenSolver on the stored step matrix;
// - the kernel's outputs against C x + D u simulated by Eigen, a run split in two, and
//   two steps of T against one step of 2T;
// - angles: zoh against exp([[A, 0, B], [S, 0, 0], [0, 0, 0]] T) (S picks the speeds),
//   tustin against the trapezoidal rule on the chain augmented with theta' = w (Eigen's
//   LU solve), component against each component's own exponential with its angle as a
//   third state, applied to the signals the kernel held over each step;
// - every caller buffer sized by the published macros and fenced by guard values.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <unsupported/Eigen/MatrixFunctions>

#include "chains.hpp"
#include "check.hpp"
#include "sixpole/sixpole.h"

using namespace sptest;

namespace {

#if SP_REAL_IS_FLOAT
const char *const variant = "float";
// One rounding of each coefficient to float (2^-24) plus summation in norm.
const double tol_coeff = 2e-7;
const double tol_run = 1e-4;
#else
const char *const variant = "double";
const double tol_coeff = 1e-12;
const double tol_run = 1e-10;
#endif

std::mt19937_64 rng(0x5e7b01e);

const double guard_value = -1.2345e300;
const size_t guard_len = 4096;

// A caller buffer of exactly `len` elements followed by guard values.
template <typename T>
struct Fenced {
    std::vector<T> buf;
    size_t len;

    explicit Fenced(size_t n) : buf(n + guard_len, static_cast<T>(0)), len(n)
    {
        for (size_t i = n; i < buf.size(); ++i) {
            buf[i] = static_cast<T>(guard_value);
        }
    }

    T *data() { return buf.data(); }

    bool intact() const
    {
        for (size_t i = len; i < buf.size(); ++i) {
            if (buf[i] != static_cast<T>(guard_value)) {
                return false;
            }
        }
        return true;
    }
};

struct Plant {
    sp_plant_t p;
    Fenced<sp_real_t> storage;
    int status;
    bool work_intact;

    Plant(const Case &cs, double step, sp_method_t method, int angles = 0)
        : p(), storage(static_cast<size_t>(SP_COEFF_LEN(static_cast<int>(cs.k.size())))),
          status(0), work_intact(true)
    {
        const int n = static_cast<int>(cs.k.size());
        Fenced<double> work(static_cast<size_t>(SP_WORK_LEN(n)));
        sp_chain_t ch = as_chain(cs);
        ch.angles = angles;
        sp_diag_t diag;
        status = sp_plant_init(&p, &ch, step, method, storage.data(), storage.len, work.data(),
                               work.len, &diag);
        work_intact = work.intact();
    }
};

Worst model_err("sp_chain_model vs own A,B", 1e-15);
// The zoh errors are in units of max(tol_coeff, 10 x Eigen double's error); the raw
// worst is reported as well (1e30: reported, not checked).
Worst zoh_ad_err("zoh Ad vs Eigen exp (units)", 1.0);
Worst zoh_e_err("zoh Ad - I vs Eigen (units)", 1.0);
Worst zoh_bd_err("zoh Bd vs Eigen exp (units)", 1.0);
Worst zoh_raw_err("zoh raw relative error", 1e30);
Worst tus_ad_err("tustin Ad vs Eigen solve", tol_coeff);
Worst tus_bd_err("tustin Bd vs Eigen solve", tol_coeff);
Worst pole_err("check_poles excess vs EigenSolver", 1e-9);
Worst run_err("kernel outputs vs Eigen C x + D u", tol_run);
Worst halves_err("2 steps of T vs 1 step of 2T", SP_REAL_IS_FLOAT ? 1e-4 : 1e-10);
Worst zoh_angle_err("zoh angles vs Eigen augmented exp", tol_run);
Worst tus_angle_err("tustin angles vs Eigen augmented trapezoid", tol_run);
Worst comp_angle_err("component angle increments vs Eigen local exp", tol_run);

struct Discrete {
    MatD ad, bd;
};

Discrete lib_discrete(const Plant &pl)
{
    const int nx = pl.p.n_states;
    const int nu = SP_NU(pl.p.n_masses);
    Discrete d{MatD(nx, nx), MatD(nx, nu)};
    const int st = sp_plant_discrete(&pl.p, d.ad.data(), d.bd.data());
    check(st == SP_OK, "sp_plant_discrete status " + std::to_string(st));
    return d;
}

void check_init_component(const Plant &pl, const std::string &name)
{
    check(pl.status >= 0, name + ": sp_plant_init status " + std::to_string(pl.status));
    check(pl.work_intact, name + ": sp_plant_init wrote past SP_WORK_LEN(n) of work");
    check(pl.storage.intact(), name + ": sp_plant_init wrote past SP_COEFF_LEN(n) of storage");
}

void check_init(const Plant &pl, const std::string &name)
{
    check(pl.status == SP_OK || pl.status == SP_WARN_POLES,
          name + ": sp_plant_init status " + std::to_string(pl.status));
    check(pl.work_intact, name + ": sp_plant_init wrote past SP_WORK_LEN(n) of work");
    check(pl.storage.intact(), name + ": sp_plant_init wrote past SP_COEFF_LEN(n) of storage");
}

void model_case(const Case &cs)
{
    const Model own = own_model(cs.k);
    const sp_chain_t ch = as_chain(cs);
    const int nx = sp_chain_states(&ch);
    check(nx == own.a.rows(), cs.name + ": sp_chain_states " + std::to_string(nx));
    MatD a(nx, nx), b(nx, SP_NU(ch.n_masses));
    sp_diag_t diag;
    const int got = sp_chain_model(&ch, a.data(), b.data(), &diag);
    check(got == nx, cs.name + ": sp_chain_model returned " + std::to_string(got));
    if (got == nx) {
        model_err.add(std::max(rel_error(a, own.a), rel_error(b, own.b)), cs.name);
    }
}

void zoh_case(const Case &cs)
{
    const Model own = own_model(cs.k);
    const int nx = static_cast<int>(own.a.rows());
    const int nu = static_cast<int>(own.b.cols());
    MatL aug = MatL::Zero(nx + nu, nx + nu);
    aug.topLeftCorner(nx, nx) = own.a * static_cast<ld>(cs.step);
    aug.topRightCorner(nx, nu) = own.b * static_cast<ld>(cs.step);
    const MatL ex = aug.exp();
    const MatL ad_ref = ex.topLeftCorner(nx, nx);
    const MatL bd_ref = ex.topRightCorner(nx, nu);
    // E = exp(AT) - I with full relative accuracy: A T phi1(A T).
    MatL big = MatL::Zero(2 * nx, 2 * nx);
    big.topLeftCorner(nx, nx) = aug.topLeftCorner(nx, nx);
    big.topRightCorner(nx, nx) = MatL::Identity(nx, nx);
    const MatL e_ref = aug.topLeftCorner(nx, nx) * MatL(big.exp()).topRightCorner(nx, nx);

    // Eigen's double exponential on the same matrices gives the accuracy that the
    // conditioning allows; the tolerance is the larger of tol_coeff and ten times that.
    const Eigen::MatrixXd aug_d = aug.cast<double>();
    const Eigen::MatrixXd ex_d = aug_d.exp();
    Eigen::MatrixXd big_d = big.cast<double>();
    const Eigen::MatrixXd e_d =
        aug_d.topLeftCorner(nx, nx) * Eigen::MatrixXd(big_d.exp()).topRightCorner(nx, nx);
    const double base_ad = rel_error(MatD(ex_d.topLeftCorner(nx, nx)), ad_ref);
    const double base_bd = rel_error(MatD(ex_d.topRightCorner(nx, nu)), bd_ref);
    const double base_e = rel_error(MatD(e_d), e_ref);

    const Plant pl(cs, cs.step, sp_method_zoh);
    check_init(pl, cs.name + " zoh");
    if (pl.status < 0) {
        return;
    }
    const Discrete d = lib_discrete(pl);
    const double err_ad = rel_error(d.ad, ad_ref);
    const double err_bd = rel_error(d.bd, bd_ref);
    // Ad - I recovers the stored increment exactly when it is larger than about eps; the
    // allowance covers the rounding of 1 + E in sp_plant_discrete's double result.
    const MatD e = d.ad - MatD::Identity(nx, nx);
    const double floor_e = 4.0 * 2.2e-16 * std::sqrt(static_cast<double>(nx)) /
                           static_cast<double>(e_ref.norm());
    const double err_e = std::max(0.0, rel_error(e, e_ref) - floor_e);
    // Reported in units of each case's tolerance.
    zoh_ad_err.add(err_ad / std::max(tol_coeff, 10.0 * base_ad), cs.name + " " + sci(err_ad));
    zoh_bd_err.add(err_bd / std::max(tol_coeff, 10.0 * base_bd), cs.name + " " + sci(err_bd));
    zoh_e_err.add(err_e / std::max(tol_coeff, 10.0 * base_e), cs.name + " " + sci(err_e));
    zoh_raw_err.add(std::max(err_ad, std::max(err_bd, err_e)), cs.name);
}

void tustin_case(const Case &cs)
{
    const Model own = own_model(cs.k);
    const int nx = static_cast<int>(own.a.rows());
    const ld t = static_cast<ld>(cs.step);
    const MatL id = MatL::Identity(nx, nx);
    const Eigen::PartialPivLU<MatL> lu(id - own.a * (t / 2));
    const MatL ad_ref = lu.solve(id + own.a * (t / 2));
    const MatL bd_ref = lu.solve(own.b * t);
    const Plant pl(cs, cs.step, sp_method_tustin);
    check_init(pl, cs.name + " tustin");
    if (pl.status < 0) {
        return;
    }
    const Discrete d = lib_discrete(pl);
    tus_ad_err.add(rel_error(d.ad, ad_ref), cs.name);
    tus_bd_err.add(rel_error(d.bd, bd_ref), cs.name);
}

// |1 + mu| - 1 without cancellation.
ld excess_of(std::complex<ld> mu)
{
    const ld num = 2 * mu.real() + std::norm(mu);
    return num / (std::abs(std::complex<ld>(1) + mu) + 1);
}

void poles_case(const Case &cs, sp_method_t method)
{
    const Plant pl(cs, cs.step, method);
    check_init(pl, cs.name + " poles");
    if (pl.status < 0) {
        return;
    }
    const Discrete d = lib_discrete(pl);
    const int nx = pl.p.n_states;
    const MatL e = (d.ad - MatD::Identity(nx, nx)).cast<ld>();
    Eigen::EigenSolver<MatL> es(e, false);
    ld ref = -1;
    for (int i = 0; i < nx; ++i) {
        ref = std::max(ref, excess_of(es.eigenvalues()(i)));
    }
    const int n = pl.p.n_masses;
    Fenced<double> work(static_cast<size_t>(SP_WORK_LEN(n)));
    double excess = 0.0;
    const int st = sp_plant_check_poles(&pl.p, &excess, work.data(), work.len);
    check(work.intact(), cs.name + ": sp_plant_check_poles wrote past SP_WORK_LEN(n)");
    check(st == SP_OK || st == SP_WARN_POLES,
          cs.name + ": sp_plant_check_poles status " + std::to_string(st));
    const double mu_max = static_cast<double>(es.eigenvalues().cwiseAbs().maxCoeff());
    const double err = std::fabs(excess - static_cast<double>(ref)) / std::max(mu_max, 1e-300);
    pole_err.add(err, cs.name + (method == sp_method_zoh ? " zoh" : " tustin"));
    // The status must agree with the sign whenever the sign is clear.
    const double margin = 1e-8 * mu_max;
    if (static_cast<double>(ref) > margin) {
        check(st == SP_WARN_POLES,
              cs.name + ": growing mode not reported (excess " + sci(excess) + ", Eigen " +
                  sci(static_cast<double>(ref)) + ", max|mu| " + sci(mu_max) + ", ||E||_1 " +
                  sci(e.cwiseAbs().colwise().sum().maxCoeff()) + ")");
#if SP_REAL_IS_FLOAT
        check(pl.status == SP_WARN_POLES, cs.name + ": float sp_plant_init did not warn");
#endif
    } else if (static_cast<double>(ref) < -margin) {
        check(st == SP_OK, cs.name + ": stable plant reported as growing");
        check(pl.status == SP_OK, cs.name + ": stable plant init status " +
                                      std::to_string(pl.status));
    }
}

// Runs the kernel for `steps` steps with the given inputs; returns the outputs as rows.
MatD run_kernel(const sp_plant_t &p, std::vector<sp_real_t> &x, const MatD &u)
{
    const int n = p.n_masses;
    MatD y(u.rows(), SP_NY(n));
    std::vector<sp_real_t> ur(static_cast<size_t>(SP_NU(n))), yr(static_cast<size_t>(SP_NY(n)));
    for (int k = 0; k < u.rows(); ++k) {
        for (int j = 0; j < SP_NU(n); ++j) {
            ur[static_cast<size_t>(j)] = static_cast<sp_real_t>(u(k, j));
        }
        sp_step(&p, x.data(), ur.data(), yr.data());
        for (int j = 0; j < SP_NY(n); ++j) {
            y(k, j) = static_cast<double>(yr[static_cast<size_t>(j)]);
        }
    }
    return y;
}

MatD random_inputs(const Case &cs, int rows, int hold)
{
    const int n = static_cast<int>(cs.k.size());
    std::normal_distribution<double> g(0.0, 1.0);
    const bool grounded = cs.k[0].stiffness_nm_rad > 0.0 || cs.k[0].damping_nms_rad > 0.0;
    MatD u = MatD::Zero(rows, n + 1);
    for (int k = 0; k < rows; k += hold) {
        Eigen::RowVectorXd level(n + 1);
        for (int j = 0; j < n; ++j) {
            level(j) = 10.0 * cs.k[static_cast<size_t>(j)].inertia_kg_m2 * g(rng);
        }
        level(n) = grounded ? 10.0 * g(rng) : 0.0;
        for (int r = k; r < std::min(rows, k + hold); ++r) {
            u.row(r) = level;
        }
    }
    return u;
}

double columnwise_error(const MatD &got, const MatL &want)
{
    double worst = 0.0;
    for (int j = 0; j < got.cols(); ++j) {
        worst = std::max(worst, rel_error(got.col(j), want.col(j)));
    }
    return worst;
}

void run_case(const Case &cs)
{
    const int n = static_cast<int>(cs.k.size());
    const Plant pl(cs, cs.step, sp_method_zoh);
    check_init(pl, cs.name + " run");
    if (pl.status < 0) {
        return;
    }
    const Model own = own_model(cs.k);
    const int nx = static_cast<int>(own.a.rows());
    const int nu = n + 1;
    MatL aug = MatL::Zero(nx + nu, nx + nu);
    aug.topLeftCorner(nx, nx) = own.a * static_cast<ld>(cs.step);
    aug.topRightCorner(nx, nu) = own.b * static_cast<ld>(cs.step);
    const MatL ex = aug.exp();
    const int steps = 150;
    const MatD u = random_inputs(cs, steps, 7);
    MatL want(steps, 3 * n);
    Eigen::Matrix<ld, Eigen::Dynamic, 1> x = Eigen::Matrix<ld, Eigen::Dynamic, 1>::Zero(nx);
    for (int k = 0; k < steps; ++k) {
        const Eigen::Matrix<ld, Eigen::Dynamic, 1> uk = u.row(k).transpose().cast<ld>();
        want.row(k) = (own.c * x + own.d * uk).transpose();
        x = ex.topLeftCorner(nx, nx) * x + ex.topRightCorner(nx, nu) * uk;
    }
    Fenced<sp_real_t> xs(static_cast<size_t>(SP_STATE_LEN(n)));
    sp_state_zero(&pl.p, xs.data());
    std::vector<sp_real_t> state(xs.buf.begin(), xs.buf.begin() + static_cast<long>(xs.len));
    const MatD got = run_kernel(pl.p, state, u);
    run_err.add(columnwise_error(got.leftCols(3 * n), want), cs.name);
    check(got.rightCols(n).isZero(0.0), cs.name + ": a plant without angles output angles");

    // Split in two: the first part, the state carried into a fresh buffer, the rest on a
    // second plant sharing the same coefficients. Same arithmetic, so equal bit for bit.
    const int first = steps / 3;
    std::vector<sp_real_t> s1(static_cast<size_t>(SP_STATE_LEN(n)));
    sp_state_zero(&pl.p, s1.data());
    const MatD y1 = run_kernel(pl.p, s1, u.topRows(first));
    std::vector<sp_real_t> s2(s1);
    sp_plant_t shared = pl.p;
    const MatD y2 = run_kernel(shared, s2, u.bottomRows(steps - first));
    MatD joined(steps, SP_NY(n));
    joined << y1, y2;
    check(joined == got, cs.name + ": a run split in two differs from one run");
    check(s2 == state, cs.name + ": final state of the split run differs");
}

// The angle of every mass in turns, count and fraction added in long double.
Eigen::Matrix<ld, Eigen::Dynamic, 1> lib_turns(const sp_plant_t &p, const std::vector<sp_real_t> &x)
{
    const int n = p.n_masses;
    Eigen::Matrix<ld, Eigen::Dynamic, 1> t(n);
    for (int i = 1; i <= n; ++i) {
        long turns = 0;
        double fraction = 0.0;
        const int st = sp_plant_angle(&p, x.data(), i, &turns, &fraction);
        check(st == SP_OK && std::abs(fraction) < 1.0, "sp_plant_angle of a running plant");
        t(i - 1) = static_cast<ld>(turns) + static_cast<ld>(fraction);
    }
    return t;
}

// zoh and tustin plants with angles: the angles after every step against the augmented
// system [x; theta] stepped by Eigen; the speeds, moments and twists unchanged.
void angle_case(const Case &cs, sp_method_t method)
{
    const int n = static_cast<int>(cs.k.size());
    const std::string name = cs.name + (method == sp_method_zoh ? " zoh" : " tustin") + " angles";
    const Plant pl(cs, cs.step, method, 1);
    check_init(pl, name);
    if (pl.status < 0) {
        return;
    }
    const Model own = own_model(cs.k);
    const int nx = static_cast<int>(own.a.rows());
    const int nu = n + 1;
    const int na = nx + n;
    MatL a_aug = MatL::Zero(na, na);
    MatL b_aug = MatL::Zero(na, nu);
    a_aug.topLeftCorner(nx, nx) = own.a;
    b_aug.topRows(nx) = own.b;
    for (int i = 0; i < n; ++i) {
        a_aug(nx + i, i) = 1;  // theta_i' = w_i
    }
    const ld t = static_cast<ld>(cs.step);
    MatL ad, bd;
    if (method == sp_method_zoh) {
        MatL z = MatL::Zero(na + nu, na + nu);
        z.topLeftCorner(na, na) = a_aug * t;
        z.topRightCorner(na, nu) = b_aug * t;
        const MatL ex = z.exp();
        ad = ex.topLeftCorner(na, na);
        bd = ex.topRightCorner(na, nu);
    } else {
        const MatL id = MatL::Identity(na, na);
        const Eigen::PartialPivLU<MatL> lu(id - a_aug * (t / 2));
        ad = lu.solve(id + a_aug * (t / 2));
        bd = lu.solve(b_aug * t);
    }
    const int steps = 150;
    const MatD u = random_inputs(cs, steps, 7);
    const ld two_pi = 6.283185307179586476925286766559L;
    MatL want(steps, n);
    MatD got(steps, n);
    Eigen::Matrix<ld, Eigen::Dynamic, 1> z = Eigen::Matrix<ld, Eigen::Dynamic, 1>::Zero(na);
    Fenced<sp_real_t> xs(static_cast<size_t>(SP_STATE_LEN(n)));
    sp_state_zero(&pl.p, xs.data());
    std::vector<sp_real_t> x(xs.buf.begin(), xs.buf.begin() + static_cast<long>(xs.len));
    std::vector<sp_real_t> ur(static_cast<size_t>(nu)), yr(static_cast<size_t>(SP_NY(n)));
    std::vector<sp_real_t> x_off(x);
    const Plant off(cs, cs.step, method, 0);
    std::vector<sp_real_t> y_off(yr);
    bool same = true;
    for (int k = 0; k < steps; ++k) {
        for (int j = 0; j < nu; ++j) {
            ur[static_cast<size_t>(j)] = static_cast<sp_real_t>(u(k, j));
        }
        sp_step(&pl.p, xs.data(), ur.data(), yr.data());
        sp_step(&off.p, x_off.data(), ur.data(), y_off.data());
        same = same && std::memcmp(yr.data(), y_off.data(), sizeof(sp_real_t) * 3 * n) == 0;
        z = ad * z + bd * u.row(k).transpose().cast<ld>();
        std::copy(xs.buf.begin(), xs.buf.begin() + static_cast<long>(xs.len), x.begin());
        want.row(k) = z.tail(n).transpose();
        got.row(k) = (lib_turns(pl.p, x) * two_pi).cast<double>().transpose();
    }
    check(same, name + ": angles changed the other outputs");
    check(xs.intact(), name + ": sp_step wrote past SP_STATE_LEN(n)");
    Worst &err = method == sp_method_zoh ? zoh_angle_err : tus_angle_err;
    err.add(columnwise_error(got, want), name);
}

// The component-wise scheme's angle rule: over each step component i integrates its
// speed with its own dynamics, w_{i-1} and M_{i+1} held at their values at the start of
// the step (its speed's rule). Each step's increments against that exponential, computed
// here from the component's parameters with the kernel's own held signals.
void component_angle_case(const Case &cs)
{
    const int n = static_cast<int>(cs.k.size());
    const std::string name = cs.name + " component angles";
    const Plant pl(cs, cs.step, sp_method_component, 1);
    check_init_component(pl, name);
    if (pl.status < 0) {
        return;
    }
    std::vector<MatL> local;
    const ld t = static_cast<ld>(cs.step);
    for (int i = 0; i < n; ++i) {
        const sp_component_t &m = cs.k[static_cast<size_t>(i)];
        const ld inv = 1 / static_cast<ld>(m.inertia_kg_m2);
        // The shaft's driving end turns at g_i w_{i-1}; mass i feels g_{i+1} M_{i+1}.
        auto factor = [&](int j) {
            const double r = j < n ? cs.k[static_cast<size_t>(j)].gear_ratio : 0.0;
            return r > 0.0 || r < 0.0 ? 1 / static_cast<ld>(r) : static_cast<ld>(1);
        };
        MatL z = MatL::Zero(6, 6);  // states w, phi, theta; inputs w_{i-1}, M_{i+1}, tau_i
        z(0, 0) = -static_cast<ld>(m.damping_nms_rad + m.friction_nms_rad) * inv;
        z(0, 1) = static_cast<ld>(m.stiffness_nm_rad) * inv;
        z(0, 3) = static_cast<ld>(m.damping_nms_rad) * inv * factor(i);
        z(0, 4) = -inv * factor(i + 1);
        z(0, 5) = inv;
        z(1, 0) = -1;
        z(1, 3) = factor(i);
        z(2, 0) = 1;
        local.push_back(MatL((z * t).exp()));
    }
    const int steps = 40;
    const MatD u = random_inputs(cs, steps, 7);
    const ld two_pi = 6.283185307179586476925286766559L;
    std::vector<sp_real_t> x(static_cast<size_t>(SP_STATE_LEN(n)));
    sp_state_zero(&pl.p, x.data());
    std::vector<sp_real_t> ur(static_cast<size_t>(n + 1)), yr(static_cast<size_t>(SP_NY(n)));
    MatL want(steps, n);
    MatD got(steps, n);
    for (int k = 0; k < steps; ++k) {
        for (int j = 0; j <= n; ++j) {
            ur[static_cast<size_t>(j)] = static_cast<sp_real_t>(u(k, j));
        }
        const std::vector<sp_real_t> before(x);
        sp_step(&pl.p, x.data(), ur.data(), yr.data());
        for (int i = 0; i < n; ++i) {
            Eigen::Matrix<ld, 6, 1> v;
            const sp_component_t &m = cs.k[static_cast<size_t>(i)];
            v(0) = static_cast<ld>(before[static_cast<size_t>(i)]);
            v(1) = m.stiffness_nm_rad > 0.0 ? static_cast<ld>(before[pl.p.twist[i]]) : 0;
            v(2) = 0;
            v(3) = static_cast<ld>(i == 0 ? ur[static_cast<size_t>(n)]
                                          : before[static_cast<size_t>(i - 1)]);
            v(4) = i + 1 < n ? static_cast<ld>(yr[static_cast<size_t>(SP_Y_SHAFT(n, i + 2))]) : 0;
            v(5) = static_cast<ld>(ur[static_cast<size_t>(i)]);
            want(k, i) = local[static_cast<size_t>(i)].row(2).dot(v) / two_pi;
            const size_t tf = static_cast<size_t>(SP_X_FRACTION(n, i + 1));
            const size_t tt = static_cast<size_t>(SP_X_TURNS(n, i + 1));
            got(k, i) = (static_cast<double>(x[tt]) - static_cast<double>(before[tt])) +
                        (static_cast<double>(x[tf]) - static_cast<double>(before[tf]));
        }
    }
    comp_angle_err.add(columnwise_error(got, want), name);
}

// A tree has no place in the component-wise scheme: refused, naming the first mass whose
// parent is not the mass before it.
void tree_refused_case(const Case &cs)
{
    int first = 0;
    for (size_t i = 0; i < cs.k.size() && first == 0; ++i) {
        const int parent = cs.k[i].parent;
        first = parent > 0 && parent != static_cast<int>(i) ? static_cast<int>(i) + 1 : 0;
    }
    const int n = static_cast<int>(cs.k.size());
    Fenced<sp_real_t> storage(static_cast<size_t>(SP_COEFF_LEN(n)));
    Fenced<double> work(static_cast<size_t>(SP_WORK_LEN(n)));
    const sp_chain_t ch = as_chain(cs);
    sp_plant_t p;
    sp_diag_t diag;
    const int st = sp_plant_init(&p, &ch, cs.step, sp_method_component, storage.data(),
                                 storage.len, work.data(), work.len, &diag);
    if (first == 0) {
        check(st >= 0, cs.name + ": a tree that is a chain refused by the component scheme");
        return;
    }
    check(st == SP_ERR_PARAMETER && diag.mass == first && diag.param == sp_param_parent,
          cs.name + ": component scheme on a tree: status " + std::to_string(st) + " mass " +
              std::to_string(diag.mass) + " (first branch at " + std::to_string(first) + ")");
}

void halves_case(const Case &cs)
{
    const int n = static_cast<int>(cs.k.size());
    const Plant fine(cs, cs.step, sp_method_zoh);
    const Plant coarse(cs, 2.0 * cs.step, sp_method_zoh);
    if (fine.status < 0 || coarse.status < 0) {
        check(false, cs.name + ": init failed for the step-halving check");
        return;
    }
    const int steps = 100;
    const MatD uc = random_inputs(cs, steps, 3);
    MatD uf(2 * steps, n + 1);
    for (int k = 0; k < steps; ++k) {
        uf.row(2 * k) = uc.row(k);
        uf.row(2 * k + 1) = uc.row(k);
    }
    std::vector<sp_real_t> xc(static_cast<size_t>(SP_STATE_LEN(n))), xf(xc);
    sp_state_zero(&coarse.p, xc.data());
    sp_state_zero(&fine.p, xf.data());
    const MatD yc = run_kernel(coarse.p, xc, uc);
    const MatD yf = run_kernel(fine.p, xf, uf);
    MatD picked(steps, SP_NY(n));
    for (int k = 0; k < steps; ++k) {
        picked.row(k) = yf.row(2 * k);
    }
    halves_err.add(columnwise_error(yc.leftCols(3 * n), picked.leftCols(3 * n).cast<ld>()),
                   cs.name);
}

void errors()
{
    const sp_component_t good = {0.01, 100.0, 0.1, 0.0, 0.0, 0, 0.0, 0.0, 0.0};
    struct Bad {
        sp_component_t k;
        sp_param_t param;
    };
    const Bad bad[] = {
        {{0.0, 1.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0}, sp_param_inertia},
        {{-1.0, 1.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0}, sp_param_inertia},
        {{NAN, 1.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0}, sp_param_inertia},
        {{INFINITY, 1.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0}, sp_param_inertia},
        {{1.0, -1.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0}, sp_param_stiffness},
        {{1.0, INFINITY, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0}, sp_param_stiffness},
        {{1.0, 1.0, -0.1, 0.0, 0.0, 0, 0.0, 0.0, 0.0}, sp_param_damping},
        {{1.0, 1.0, NAN, 0.0, 0.0, 0, 0.0, 0.0, 0.0}, sp_param_damping},
        {{1.0, 1.0, 0.0, -2.0, 0.0, 0, 0.0, 0.0, 0.0}, sp_param_friction},
        {{1.0, 1.0, 0.0, INFINITY, 0.0, 0, 0.0, 0.0, 0.0}, sp_param_friction},
        {{1.0, 1.0, 0.0, 0.0, NAN, 0, 0.0, 0.0, 0.0}, sp_param_gear},
        {{1.0, 1.0, 0.0, 0.0, -INFINITY, 0, 0.0, 0.0, 0.0}, sp_param_gear},
        {{1.0, 1.0, 0.0, 0.0, 0.0, -1, 0.0, 0.0, 0.0}, sp_param_parent},
        {{1.0, 1.0, 0.0, 0.0, 0.0, 4, 0.0, 0.0, 0.0}, sp_param_parent},
        {{1.0, 1.0, 0.0, 0.0, 2.0, 5, 0.0, 0.0, 0.0}, sp_param_parent},
    };
    for (const Bad &b : bad) {
        std::vector<sp_component_t> k(5, good);
        k[3] = b.k;
        const sp_chain_t ch = {k.data(), 5, 0};
        std::vector<sp_real_t> storage(static_cast<size_t>(SP_COEFF_LEN(5)));
        std::vector<double> work(static_cast<size_t>(SP_WORK_LEN(5)));
        sp_plant_t p;
        sp_diag_t diag = {-7, sp_param_none};
        const int st = sp_plant_init(&p, &ch, 1e-3, sp_method_zoh, storage.data(),
                                     storage.size(), work.data(), work.size(), &diag);
        check(st == SP_ERR_PARAMETER && diag.mass == 4 && diag.param == b.param,
              std::string("bad ") + sp_param_name(b.param) + ": status " + std::to_string(st) +
                  " mass " + std::to_string(diag.mass) + " param " +
                  sp_param_name(diag.param));
    }
    std::vector<sp_component_t> k(SP_MAX_MASSES + 1, good);
    std::vector<sp_real_t> storage(static_cast<size_t>(SP_COEFF_LEN(SP_MAX_MASSES + 1)));
    std::vector<double> work(static_cast<size_t>(SP_WORK_LEN(SP_MAX_MASSES + 1)));
    sp_plant_t p;
    sp_diag_t diag;
    sp_chain_t ch = {k.data(), SP_MAX_MASSES + 1, 0};
    check(sp_plant_init(&p, &ch, 1e-3, sp_method_zoh, storage.data(), storage.size(),
                        work.data(), work.size(), &diag) == SP_ERR_COUNT,
          "too many masses is not SP_ERR_COUNT");
    ch.n_masses = 0;
    check(sp_chain_validate(&ch, &diag) == SP_ERR_COUNT, "no masses is not SP_ERR_COUNT");
    ch.n_masses = 3;
    const double steps[] = {0.0, -1e-3, NAN, INFINITY};
    for (double s : steps) {
        check(sp_plant_init(&p, &ch, s, sp_method_zoh, storage.data(), storage.size(),
                            work.data(), work.size(), &diag) == SP_ERR_STEP &&
                  diag.param == sp_param_step,
              "step " + sci(s) + " is not SP_ERR_STEP");
    }
    check(sp_plant_init(&p, &ch, 1e-3, sp_method_zoh, storage.data(),
                        static_cast<size_t>(SP_COEFF_LEN(3)) - 1, work.data(), work.size(),
                        &diag) == SP_ERR_STORAGE,
          "short coefficient storage is not SP_ERR_STORAGE");
    check(sp_plant_init(&p, &ch, 1e-3, sp_method_zoh, storage.data(), storage.size(),
                        work.data(), static_cast<size_t>(SP_WORK_LEN(3)) - 1,
                        &diag) == SP_ERR_STORAGE,
          "short work is not SP_ERR_STORAGE");
    check(sp_plant_init(&p, &ch, 1e-3, static_cast<sp_method_t>(7), storage.data(),
                        storage.size(), work.data(), work.size(), &diag) == SP_ERR_ARGUMENT,
          "unknown method is not SP_ERR_ARGUMENT");
    check(sp_plant_init(&p, &ch, 1e-3, sp_method_component, storage.data(), storage.size(),
                        work.data(), work.size(), &diag) == SP_OK,
          "component plant init failed");
    // For the component-wise scheme sp_plant_discrete gives the step matrix of the whole
    // coupled scheme: one kernel step from any state must equal Ad x + Bd u.
    const int nx = p.n_states;
    const int nu = SP_NU(3);
    MatD ad(nx, nx), bd(nx, nu);
    check(sp_plant_discrete(&p, ad.data(), bd.data()) == SP_OK,
          "sp_plant_discrete of a component plant failed");
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> uni(-1.0, 1.0);
    std::vector<sp_real_t> x(static_cast<size_t>(SP_STATE_LEN(3)), 0), u(static_cast<size_t>(nu)),
        y(static_cast<size_t>(SP_NY(3)));
    Eigen::VectorXd xv(nx), uv(nu);
    for (int i = 0; i < nx; ++i) {
        x[static_cast<size_t>(i)] = static_cast<sp_real_t>(uni(rng));
        xv(i) = static_cast<double>(x[static_cast<size_t>(i)]);
    }
    for (int i = 0; i < nu; ++i) {
        u[static_cast<size_t>(i)] = static_cast<sp_real_t>(uni(rng));
        uv(i) = static_cast<double>(u[static_cast<size_t>(i)]);
    }
    sp_step(&p, x.data(), u.data(), y.data());
    const Eigen::VectorXd want = ad * xv + bd * uv;
    double worst = 0.0;
    for (int i = 0; i < nx; ++i) {
        worst = std::max(worst, std::abs(static_cast<double>(x[static_cast<size_t>(i)]) - want(i)) /
                                    (1.0 + std::abs(want(i))));
    }
    check(worst < (SP_REAL_IS_FLOAT ? 1e-5 : 1e-13),
          "component plant: one step differs from sp_plant_discrete's Ad x + Bd u by " + sci(worst));
}

// Undamped chains have every pole on the unit circle; one rounding to float moves some
// outside, which the float build must report. Returns how many plants warned.
int undamped_cases()
{
    int warned = 0;
    for (int trial = 0; trial < 12; ++trial) {
        const int n = 2 + trial % 5;
        const Case cs = random_case(rng, n, undamped);
        const Plant pl(cs, cs.step, sp_method_zoh);
        poles_case(cs, sp_method_zoh);
        warned += pl.status == SP_WARN_POLES;
    }
    return warned;
}

}  // namespace

int main()
{
    std::printf("variant %s\n", variant);
    const int sizes[] = {1, 2, 3, 4, 7, 12, 20, 33, 64};
    for (int kind = 0; kind < kind_count; ++kind) {
        for (int n : sizes) {
            const Case cs = random_case(rng, n, kind);
            model_case(cs);
            zoh_case(cs);
            tustin_case(cs);
            if (n <= 33) {
                poles_case(cs, sp_method_zoh);
                poles_case(cs, sp_method_tustin);
                run_case(cs);
                halves_case(cs);
                angle_case(cs, sp_method_zoh);
                angle_case(cs, sp_method_tustin);
                component_angle_case(cs);
            }
        }
    }
    // Gears on a chain and on random trees: the same checks against the test's own model
    // with the gear factors and parents; the component scheme takes the geared chains and
    // refuses the trees.
    const int tree_sizes[] = {2, 3, 5, 9, 17, 33};
    for (int kind = 0; kind < kind_count; ++kind) {
        for (int n : tree_sizes) {
            const Case base = random_case(rng, n, kind);
            for (int branch = 0; branch < 2; ++branch) {
                const Case cs = geared_case(rng, base, branch != 0);
                model_case(cs);
                zoh_case(cs);
                tustin_case(cs);
                if (n <= 17) {
                    poles_case(cs, sp_method_zoh);
                    run_case(cs);
                    halves_case(cs);
                    angle_case(cs, sp_method_zoh);
                    angle_case(cs, sp_method_tustin);
                }
                if (branch == 0 && n <= 17) {
                    component_angle_case(cs);
                } else if (branch != 0) {
                    tree_refused_case(cs);
                }
            }
        }
    }
    const int warned = undamped_cases();
    std::printf("undamped plants whose rounded poles left the unit disc: %d of 12\n", warned);
#if SP_REAL_IS_FLOAT
    check(warned > 0, "no undamped float plant warned: the guard was never exercised");
#endif
    errors();
    model_err.report();
    zoh_ad_err.report();
    zoh_e_err.report();
    zoh_bd_err.report();
    zoh_raw_err.report();
    tus_ad_err.report();
    tus_bd_err.report();
    pole_err.report();
    run_err.report();
    halves_err.report();
    zoh_angle_err.report();
    tus_angle_err.report();
    comp_angle_err.report();
    return finish(SP_REAL_IS_FLOAT ? "discrete_test (float)" : "discrete_test (double)");
}
