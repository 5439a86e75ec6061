// The banded kernel (sp_kernel_banded) against Eigen and against the dense kernel:
// - its step matrix (sp_plant_discrete) against Eigen's exp([[A, B], [0, 0]] T) in long
//   double, from the test's own chain model (chains.hpp);
// - 10^5 steps of the banded and the dense plant under the same piecewise-constant inputs;
// - sp_plant_init's choice and the truncation bound it reports.
// Chains: the benchmark's uniform chain, a geared one, a stiff one (h w_max about 6) and
// random mixed chains.
#include <cstdio>
#include <random>
#include <vector>

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>

#include "chains.hpp"

using namespace sptest;

namespace {

Worst mat_err("banded [Ad Bd] vs Eigen exp (relative)", 1e-13);
// The dense kernel itself rounds at this level over 1e5 steps of a stiff chain.
Worst run_err("banded vs dense over the run (relative)", 5e-12);

std::vector<sp_component_t> uniform(int n, double c)
{
    std::vector<sp_component_t> k(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
        sp_component_t &m = k[static_cast<size_t>(i)];
        m.inertia_kg_m2 = i == 0 ? 0.012 : 0.030;
        m.stiffness_nm_rad = i == 0 ? 0.0 : c;
        m.damping_nms_rad = i == 0 ? 0.0 : 0.35;
        m.friction_nms_rad = i == 0 ? 0.002 : 0.01;
        m.gear_ratio = 0.0;
        m.parent = 0;
    }
    return k;
}

struct Plant {
    sp_plant_t p;
    std::vector<sp_real_t> coeff;
    int status;
};

Plant make(const Case &cs, sp_kernel_t kernel)
{
    const int n = static_cast<int>(cs.k.size());
    Plant out;
    const size_t cl = static_cast<size_t>(SP_COEFF_LEN(n) + SP_BAND_COEFF_LEN(n));
    const size_t wl = static_cast<size_t>(SP_WORK_LEN(n) + SP_BAND_WORK_LEN(n));
    out.coeff.assign(cl, 0);
    std::vector<double> work(wl);
    const sp_chain_t chain = as_chain(cs);
    out.status = sp_plant_init_kernel(&out.p, &chain, cs.step, sp_method_zoh, kernel,
                                      out.coeff.data(), cl, work.data(), wl, nullptr);
    return out;
}

void against_eigen(const Case &cs, const Plant &b)
{
    const int n = static_cast<int>(cs.k.size());
    const Model own = own_model(cs.k);
    const int nx = static_cast<int>(own.a.rows());
    const int nu = n + 1;
    MatL aug = MatL::Zero(nx + nu, nx + nu);
    aug.topLeftCorner(nx, nx) = own.a * static_cast<ld>(cs.step);
    aug.topRightCorner(nx, nu) = own.b * static_cast<ld>(cs.step);
    const MatL ex = aug.exp();
    MatD ad(nx, nx), bd(nx, nu);
    check(sp_plant_discrete(&b.p, ad.data(), bd.data()) == SP_OK, cs.name + ": discrete");
    mat_err.add(rel_error(ad, ex.topLeftCorner(nx, nx)), cs.name + " Ad");
    mat_err.add(rel_error(bd, ex.topRightCorner(nx, nu)), cs.name + " Bd");
}

void against_dense(const Case &cs, const Plant &b, const Plant &d, int steps)
{
    const int n = static_cast<int>(cs.k.size());
    std::vector<sp_real_t> xb(static_cast<size_t>(SP_STATE_LEN(n)), 0);
    std::vector<sp_real_t> xd(xb);
    std::vector<sp_real_t> u(static_cast<size_t>(SP_NU(n)), 0);
    std::vector<sp_real_t> yb(static_cast<size_t>(SP_NY(n)));
    std::vector<sp_real_t> yd(yb);
    std::mt19937_64 rng(12);
    std::uniform_real_distribution<double> level(-1.0, 1.0);
    double diff = 0.0;
    double big = 0.0;
    for (int s = 0; s < steps; ++s) {
        if (s % 1000 == 0) {
            for (int i = 0; i <= n; ++i) {
                u[static_cast<size_t>(i)] = static_cast<sp_real_t>(level(rng) * (i == n ? 10 : 1));
            }
        }
        sp_step(&b.p, xb.data(), u.data(), yb.data());
        sp_step(&d.p, xd.data(), u.data(), yd.data());
        for (size_t i = 0; i < yb.size(); ++i) {
            diff = std::max(diff, std::fabs(static_cast<double>(yb[i] - yd[i])));
            big = std::max(big, std::fabs(static_cast<double>(yd[i])));
        }
    }
    run_err.add(diff / big, cs.name);
    std::printf("%s: band %d, %d sub-steps, bound %s, banded vs dense %s\n", cs.name.c_str(),
                b.p.band, b.p.substeps, sci(b.p.trunc_bound).c_str(), sci(diff / big).c_str());
}

void one(const Case &cs, int steps, bool expect_tight)
{
    const Plant b = make(cs, sp_kernel_banded);
    const Plant d = make(cs, sp_kernel_dense);
    check(b.status == SP_OK && b.p.kernel == sp_kernel_banded, cs.name + ": banded init");
    check(d.status == SP_OK && d.p.kernel == sp_kernel_dense && d.p.trunc_bound <= 0.0,
          cs.name + ": dense init");
    if (b.status != SP_OK || d.status != SP_OK) {
        return;
    }
    check(b.p.band >= 1 && b.p.band <= SP_BAND_MAX && b.p.substeps >= 1,
          cs.name + ": band and sub-steps in range");
    if (expect_tight) {
        check(b.p.trunc_bound <= 4 * 2.220446049250313e-16,
              cs.name + ": bound at rounding level, " + sci(b.p.trunc_bound));
    }
    against_eigen(cs, b);
    against_dense(cs, b, d, steps);
}

}  // namespace

int main()
{
    one(Case{uniform(64, 850.0), 1e-3, "uniform-64"}, 100000, true);
    std::vector<sp_component_t> geared = uniform(40, 850.0);
    for (size_t i = 1; i < geared.size(); i += 3) {
        geared[i].gear_ratio = i % 2 == 0 ? 2.5 : -0.8;
    }
    one(Case{geared, 1e-3, "geared-40"}, 100000, true);
    // h sqrt(c / I_min) = 1e-3 sqrt(1e6 / 0.03) ~ 5.8: the stiff case.
    one(Case{uniform(40, 1e6), 1e-3, "stiff-40"}, 100000, true);
    std::mt19937_64 rng(7);
    for (int r = 0; r < 3; ++r) {
        Case cs = random_case(rng, 24, mixed);
        for (sp_component_t &m : cs.k) {
            m.parent = 0;
        }
        one(cs, 20000, false);
    }

    // auto: a long chain with the dense sizes gets the banded kernel, a short one dense.
    const Plant a64 = make(Case{uniform(64, 850.0), 1e-3, "auto-64"}, sp_kernel_auto);
    check(a64.status == SP_OK && a64.p.kernel == sp_kernel_banded, "auto chooses banded at 64");
    const Plant a8 = make(Case{uniform(8, 850.0), 1e-3, "auto-8"}, sp_kernel_auto);
    check(a8.status == SP_OK && a8.p.kernel == sp_kernel_dense, "auto keeps dense at 8");
    // A tree is dense only.
    std::vector<sp_component_t> tree = uniform(20, 850.0);
    tree[5].parent = 2;
    const Plant t = make(Case{tree, 1e-3, "tree"}, sp_kernel_banded);
    check(t.status == SP_ERR_ARGUMENT, "a tree is refused a banded kernel");
    const Plant ta = make(Case{tree, 1e-3, "tree"}, sp_kernel_auto);
    check(ta.status == SP_OK && ta.p.kernel == sp_kernel_dense, "auto keeps a tree dense");

    mat_err.report();
    run_err.report();
    std::printf("band_test: %d failures\n", failures());
    return failures() == 0 ? 0 : 1;
}
