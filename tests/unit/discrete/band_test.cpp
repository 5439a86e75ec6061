// The banded kernel (sp_kernel_banded) against Eigen and against the dense kernel:
// - its step matrix (sp_plant_discrete) against Eigen's exp([[A, B], [0, 0]] T) in long
//   double, from the test's own chain model (chains.hpp);
// - 10^5 steps of the banded and the dense plant under the same piecewise-constant inputs;
// - the truncation bound it reports against the part of Eigen's exponential that the band
//   leaves out (bound_holds: the Psi form, exp([[A, I], [0, 0]] T)), and against the
//   truncation error of the kernel's step in the bound's own scaled norm, one step or
//   many sub-steps (bound_covers_kernel; substep_bounds: random stiff chains and gear
//   trains that take sub-steps);
// - sp_plant_init's choice.
// Chains: the benchmark's uniform chain, a geared one, a stiff one (h w_max about 6),
// random mixed chains, and random long chains over 10^5 steps against the exact step
// (mild, stiff, and stiff enough for sub-steps). Trees: random branched gear trains in the
// kernel's own order of the masses, the same checks (the dense tree kernel the run's
// reference), and a star that no order makes banded.
#include <cmath>
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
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

void bound_holds(const Case &cs, const Plant &b);
bool bound_covers_kernel(const Case &cs, const sp_plant_t &p, bool expect_tight);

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
    if (b.p.substeps == 1) {
        bound_holds(cs, b);
    }
    bound_covers_kernel(cs, b.p, false);
}

// The node of each entry of [x; u], public order: the mass's position in the kernel's
// order plus one (a chain's is its mass number; a tree's band is counted in positions),
// 0 for the speed source.
std::vector<int> column_nodes(const Case &cs, const sp_plant_t &p)
{
    const int n = static_cast<int>(cs.k.size());
    std::vector<int> pos(static_cast<size_t>(n));
    for (int q = 0; q < n; ++q) {
        const size_t mass = p.band_tree ? static_cast<size_t>(p.order[q]) : static_cast<size_t>(q);
        pos[mass] = q + 1;
    }
    std::vector<int> node;
    for (int i = 0; i < n; ++i) {
        node.push_back(pos[static_cast<size_t>(i)]);
    }
    for (int i = 0; i < n; ++i) {
        if (cs.k[static_cast<size_t>(i)].stiffness_nm_rad > 0.0) {
            node.push_back(pos[static_cast<size_t>(i)]);
        }
    }
    for (int i = 0; i < n; ++i) {
        node.push_back(pos[static_cast<size_t>(i)]);
    }
    node.push_back(0);
    return node;
}

// The banded kernel applies Psi = int_0^T exp(sA) ds, the top-right block of
// exp([[A T, I T], [0, 0]]), and its bound is on the truncation of that whole exponential
// E: ||D Delta D^-1|| <= bound in the max norm for a diagonal D the init chose. Whatever D
// is, that norm is at least the Perron root of |Delta| (a nonnegative matrix's spectral
// radius is below every scaled max norm), and |Delta| is at least the part of the exact E
// beyond the band (where the banded one is zero). So the Perron root of what the band
// leaves out of Eigen's exact exponential must be within the bound; rounding does not
// enter (long double, no kernel).
void bound_holds(const Case &cs, const Plant &b)
{
    const Model own = own_model(cs.k);
    const int nx = static_cast<int>(own.a.rows());
    MatL aug = MatL::Zero(2 * nx, 2 * nx);
    aug.topLeftCorner(nx, nx) = own.a * static_cast<ld>(cs.step);
    aug.topRightCorner(nx, nx) = MatL::Identity(nx, nx) * static_cast<ld>(cs.step);
    const MatL ex = aug.exp();
    const std::vector<int> node = column_nodes(cs, b.p);
    Eigen::MatrixXd out = Eigen::MatrixXd::Zero(2 * nx, 2 * nx);
    for (int r = 0; r < nx; ++r) {
        for (int c = 0; c < 2 * nx; ++c) {
            const int gap = std::abs(node[static_cast<size_t>(r)] - node[static_cast<size_t>(c % nx)]);
            if (gap > b.p.band) {
                out(r, c) = static_cast<double>(std::fabs(ex(r, c)));
            }
        }
    }
    const Eigen::VectorXcd ev = Eigen::EigenSolver<Eigen::MatrixXd>(out, false).eigenvalues();
    const double perron = ev.cwiseAbs().maxCoeff();
    std::printf("%s: Perron root of the dropped part %s, reported bound %s\n", cs.name.c_str(),
                sci(perron).c_str(), sci(b.p.trunc_bound).c_str());
    check(perron <= b.p.trunc_bound, cs.name + ": dropped part " + sci(perron) +
                                         " beyond the reported bound " +
                                         sci(b.p.trunc_bound));
}

// What trunc_bound bounds for a plan of K = 2^k sub-steps (band.c: sp_band_discretise,
// band_stages, stage_bound, band_best). With M = T [[A, I], [0, 0]] over [x; v] (v the
// derivative's input part, held over the step) in per-mass block order and D the
// power-of-two diagonal the init balances it with (band_balance), the stage
// F~ ~ exp(M / K) - I is formed and truncated to the band, and stage_bound propagates its
// error through the k squarings: ||D ((I + F~)^K - exp(M)) D^-1|| <= bound (max norm).
// The header's claim for the user is the step's: |D (x' - x'_exact)| <= bound |D_v v|,
// v = A x + B u at the start of the step, D_v the part of D over v. The kernel's sub-step
// is x <- x + Psi~ (A x + B u), Psi~ the truncated top-right block: over [x; v] the matrix
// G = [[I + Psi~ A, Psi~], [0, I]], whose top-left block is Psi~ A, not F~'s own
// truncated block. For one step that block does not matter (x' - x = Psi~ v); over K
// sub-steps it does. The test measures the kernel's form without rounding: Eigen's
// exp(M / K) in long double, its Psi block truncated where the kernel's band ends, G^K
// against the same form untruncated raised to the same power (exp(M) computed apart
// differs from it by long double rounding, which D magnifies to 1e-13 on the stiff chains:
// that is not the band's), and the norm of the Psi part (x' - x) with the init's D (as
// band_balance's rule chooses it, re-derived below on |M| from the test's own model).

// The init's scaling d over the block order (rows w, phi; columns f, s of each mass),
// band_balance's rule: every state's row and column sums off the diagonal brought within
// a factor of about two of each other by powers of two (while that shrinks their sum below
// 0.95 of what it was), then each input column scaled so its largest entry is the largest
// of the state part; Z is seen as d_r Z_rc / d_c. blk maps the public state order to
// the block order.
std::vector<double> init_scaling(const Case &cs, const sp_plant_t &p, const Model &own,
                                 std::vector<int> &blk)
{
    const int n = static_cast<int>(cs.k.size());
    const int nx = static_cast<int>(own.a.rows());
    const std::vector<int> node = column_nodes(cs, p);
    blk.assign(static_cast<size_t>(nx), 0);
    for (int r = 0; r < nx; ++r) {
        // column_nodes: speeds first, then the twists in mass order (nodes from 1).
        blk[static_cast<size_t>(r)] = 4 * (node[static_cast<size_t>(r)] - 1) + (r < n ? 0 : 1);
    }
    const int rows = 4 * n;
    const auto state = [](int r) { return r % 4 < 2; };
    Eigen::MatrixXd m = Eigen::MatrixXd::Zero(rows, rows);
    for (int r = 0; r < nx; ++r) {
        const int br = blk[static_cast<size_t>(r)];
        for (int c = 0; c < nx; ++c) {
            m(br, blk[static_cast<size_t>(c)]) = std::fabs(static_cast<double>(own.a(r, c))) * cs.step;
        }
        m(br, br + 2) = cs.step;
    }
    std::vector<double> d(static_cast<size_t>(rows), 1.0);
    bool changed = true;
    for (int sweep = 0; changed && sweep < 32; ++sweep) {
        changed = false;
        for (int i = 0; i < rows; ++i) {
            if (!state(i)) {
                continue;
            }
            double row = 0.0;
            double col = 0.0;
            for (int j = 0; j < rows; ++j) {
                if (j != i) {
                    row += m(i, j);
                    col += m(j, i);
                }
            }
            if (!(row > 0.0 && col > 0.0)) {
                continue;
            }
            const int e = (std::ilogb(row) - std::ilogb(col)) / 2;
            const double f = std::ldexp(1.0, e);
            const double inv = std::ldexp(1.0, -e);
            if (e != 0 && col * f + row * inv < 0.95 * (col + row)) {
                m.row(i) *= inv;
                m.col(i) *= f;
                d[static_cast<size_t>(i)] *= inv;
                changed = true;
            }
        }
    }
    double big = 0.0;
    for (int j = 0; j < rows; ++j) {
        if (state(j)) {
            big = std::max(big, m.col(j).maxCoeff());
        }
    }
    for (int c = 0; c < rows; ++c) {
        const double top = m.col(c).maxCoeff();
        if (!state(c) && top > 0.0) {
            d[static_cast<size_t>(c)] = std::ldexp(1.0, -(std::ilogb(big) - std::ilogb(top)));
        }
    }
    return d;
}

// m^k, k a power of two, by squaring.
MatL power2(MatL m, int k)
{
    for (; k > 1; k /= 2) {
        m = m * m;
    }
    return m;
}

// The truncation error of `applied` of the kernel's sub-steps (K of them: its step) in the
// bound's norm (see above):
// max over rows of sum_c d_r |Z_rc| / d_c over the Psi part of Z = G^K - exp(M).
double kernel_truncation(const Case &cs, const sp_plant_t &p, int applied)
{
    const Model own = own_model(cs.k);
    const int nx = static_cast<int>(own.a.rows());
    const int k = std::max(p.substeps, 1);
    MatL m = MatL::Zero(2 * nx, 2 * nx);
    m.topLeftCorner(nx, nx) = own.a * static_cast<ld>(cs.step);
    m.topRightCorner(nx, nx) = MatL::Identity(nx, nx) * static_cast<ld>(cs.step);
    const MatL exact = (m / static_cast<ld>(k)).exp();
    const std::vector<int> node = column_nodes(cs, p);
    MatL psi = exact.topRightCorner(nx, nx);
    for (int r = 0; r < nx; ++r) {
        for (int c = 0; c < nx; ++c) {
            if (std::abs(node[static_cast<size_t>(r)] - node[static_cast<size_t>(c)]) > p.band) {
                psi(r, c) = 0;
            }
        }
    }
    MatL g = MatL::Identity(2 * nx, 2 * nx);
    g.topLeftCorner(nx, nx) += psi * own.a;
    g.topRightCorner(nx, nx) = psi;
    // Against the exact sub-step in the same form, powered the same way: what remains is
    // the truncation's and not the long double rounding of two separate exponentials
    // (which the scaling D magnifies to 1e-13 on the stiff chains).
    MatL e = MatL::Identity(2 * nx, 2 * nx);
    e.topLeftCorner(nx, nx) += exact.topRightCorner(nx, nx) * own.a;
    e.topRightCorner(nx, nx) = exact.topRightCorner(nx, nx);
    const MatL z = power2(g, applied) - power2(e, applied);
    std::vector<int> blk;
    const std::vector<double> d = init_scaling(cs, p, own, blk);
    double worst = 0.0;
    for (int r = 0; r < nx; ++r) {
        const double dr = d[static_cast<size_t>(blk[static_cast<size_t>(r)])];
        double sum = 0.0;
        for (int c = 0; c < nx; ++c) {
            const double dc = d[static_cast<size_t>(blk[static_cast<size_t>(c)] + 2)];
            sum += static_cast<double>(std::fabs(z(r, nx + c))) * dr / dc;
        }
        worst = std::max(worst, sum);
    }
    return worst;
}

// The reported bound against the kernel's truncation error (kernel_truncation). For one
// step the truncated part of Psi itself, which the bound covers (bound_holds checks the
// dropped part from the other side, D-free); for sub-steps its propagation through the
// kernel's K sub-steps too. expect_tight: not vacuous either, within three orders of the
// measured error or at rounding level.
bool bound_covers_kernel(const Case &cs, const sp_plant_t &p, bool expect_tight)
{
    const double err = kernel_truncation(cs, p, std::max(p.substeps, 1));
    const double one = kernel_truncation(cs, p, 1);
    const double eps = 2.220446049250313e-16;
    const bool holds = err <= p.trunc_bound;
    std::printf("%s: %d sub-step(s), band %d: the kernel's truncation error %s (one sub-step "
                "%s), reported bound %s%s\n",
                cs.name.c_str(), std::max(p.substeps, 1), p.band, sci(err).c_str(),
                sci(one).c_str(), sci(p.trunc_bound).c_str(), holds ? "" : "  EXCEEDED");
    check(holds, cs.name + ": the kernel's truncation error " + sci(err) +
                     " beyond the reported bound " + sci(p.trunc_bound));
    if (expect_tight) {
        check(p.trunc_bound <= std::max(1e3 * err, 4 * eps),
              cs.name + ": bound " + sci(p.trunc_bound) + " vacuous against " + sci(err));
    }
    return holds;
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

// Every output of a run from a moving state under changing inputs.
std::vector<sp_real_t> outputs(const sp_plant_t &p, int steps)
{
    const int n = p.n_masses;
    std::vector<sp_real_t> x(static_cast<size_t>(SP_STATE_LEN(n)));
    std::vector<sp_real_t> u(static_cast<size_t>(SP_NU(n)), 0);
    std::vector<sp_real_t> y(static_cast<size_t>(SP_NY(n)));
    std::vector<sp_real_t> all;
    sp_state_zero(&p, x.data());
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> level(-1.0, 1.0);
    for (int i = 0; i < p.n_states; ++i) {
        x[static_cast<size_t>(i)] = static_cast<sp_real_t>(level(rng));
    }
    for (int s = 0; s < steps; ++s) {
        if (s % 100 == 0) {
            for (size_t i = 0; i < u.size(); ++i) {
                u[i] = static_cast<sp_real_t>(level(rng));
            }
        }
        sp_step(&p, x.data(), u.data(), y.data());
        all.insert(all.end(), y.begin(), y.end());
    }
    all.insert(all.end(), x.begin(), x.begin() + p.n_states);
    return all;
}

// The plant skips up to 15 elements of its storage so that the kernel's coefficients
// start on a 64-byte line: wherever the caller's buffer starts, and after a copy of the
// plant and its coefficients to another buffer (as an FMU's state copy makes), the run
// must be the same to the bit.
void buffer_independent(const Case &cs, int steps)
{
    const int n = static_cast<int>(cs.k.size());
    const size_t cl = static_cast<size_t>(SP_BAND_COEFF_LEN(n));
    const size_t wl = static_cast<size_t>(SP_BAND_WORK_LEN(n));
    std::vector<double> work(wl);
    std::vector<sp_real_t> pool(cl + 16);
    const sp_chain_t chain = as_chain(cs);
    std::vector<sp_real_t> first;
    int skips = 0;
    for (size_t at = 0; at < 16; ++at) {
        sp_plant_t p;
        const int st = sp_plant_init_kernel(&p, &chain, cs.step, sp_method_zoh,
                                            sp_kernel_banded, pool.data() + at, cl,
                                            work.data(), wl, nullptr);
        check(st == SP_OK && p.kernel == sp_kernel_banded, cs.name + ": banded init");
        if (st != SP_OK) {
            return;
        }
        const auto line = reinterpret_cast<std::uintptr_t>(p.coeff + p.band_skip);
        check(line % 64 == 0 && p.band_skip >= 0 && p.band_skip < 16,
              cs.name + ": coefficients on a 64-byte line, skip " +
                  std::to_string(p.band_skip));
        skips |= 1 << p.band_skip;
        const std::vector<sp_real_t> run = outputs(p, steps);
        const size_t used = sp_plant_coeff_used(&p);
        check(used <= cl, cs.name + ": used coefficients within SP_BAND_COEFF_LEN");
        std::vector<sp_real_t> other(used + 3);
        std::copy(p.coeff, p.coeff + used, other.begin() + 3);
        sp_plant_t q = p;
        q.coeff = other.data() + 3;
        const std::vector<sp_real_t> moved = outputs(q, steps);
        if (first.empty()) {
            first = run;
        }
        const size_t bytes = first.size() * sizeof(sp_real_t);
        check(run.size() == first.size() && std::memcmp(run.data(), first.data(), bytes) == 0,
              cs.name + ": same run with the buffer " + std::to_string(at) + " elements on");
        check(moved.size() == first.size() &&
                  std::memcmp(moved.data(), first.data(), bytes) == 0,
              cs.name + ": same run after a copy of the plant, buffer " + std::to_string(at) +
                  " elements on");
    }
    // Sixteen consecutive starts take every skip a line has room for.
    check(skips == (1 << (64 / static_cast<int>(sizeof(sp_real_t)))) - 1,
          cs.name + ": every skip taken");
    std::printf("%s: run independent of the buffer's alignment\n", cs.name.c_str());
}

// Both kernels against the exact step (Eigen's exponential in long double, propagated in
// long double) over the run; the banded one may not be worse than the dense one by more
// than a factor of two, or than 1e-12 of the state's scale. substeps: whether the case
// must take sub-steps (a step so stiff that the band of one whole step would pass the
// cap), keep one (1), or either (0).
void against_exact(const Case &cs, int steps, int substeps)
{
    const Plant b = make(cs, sp_kernel_banded);
    const Plant d = make(cs, sp_kernel_dense);
    check(b.status == SP_OK && d.status == SP_OK, cs.name + ": init");
    if (b.status != SP_OK || d.status != SP_OK) {
        return;
    }
    const int n = static_cast<int>(cs.k.size());
    const Model own = own_model(cs.k);
    const int nx = static_cast<int>(own.a.rows());
    const int nu = n + 1;
    MatL aug = MatL::Zero(nx + nu, nx + nu);
    aug.topLeftCorner(nx, nx) = own.a * static_cast<ld>(cs.step);
    aug.topRightCorner(nx, nu) = own.b * static_cast<ld>(cs.step);
    const MatL ex = aug.exp();
    const MatL ad = ex.topLeftCorner(nx, nx);
    const MatL bd = ex.topRightCorner(nx, nu);
    Eigen::Matrix<ld, Eigen::Dynamic, 1> x = Eigen::Matrix<ld, Eigen::Dynamic, 1>::Zero(nx);
    Eigen::Matrix<ld, Eigen::Dynamic, 1> uv(nu);
    std::vector<sp_real_t> xb(static_cast<size_t>(SP_STATE_LEN(n)), 0);
    std::vector<sp_real_t> xd(xb);
    std::vector<sp_real_t> u(static_cast<size_t>(nu), 0);
    std::vector<sp_real_t> y(static_cast<size_t>(SP_NY(n)));
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> level(-1.0, 1.0);
    double eb = 0.0;
    double ed = 0.0;
    double big = 0.0;
    for (int s = 0; s < steps; ++s) {
        if (s % 500 == 0) {
            for (int i = 0; i < nu; ++i) {
                u[static_cast<size_t>(i)] = static_cast<sp_real_t>(level(rng));
                uv(i) = static_cast<ld>(u[static_cast<size_t>(i)]);
            }
        }
        sp_step(&b.p, xb.data(), u.data(), y.data());
        sp_step(&d.p, xd.data(), u.data(), y.data());
        x = ad * x + bd * uv;
        for (int r = 0; r < nx; ++r) {
            const ld want = x(r);
            eb = std::max(eb, static_cast<double>(std::fabs(xb[static_cast<size_t>(r)] - want)));
            ed = std::max(ed, static_cast<double>(std::fabs(xd[static_cast<size_t>(r)] - want)));
            big = std::max(big, static_cast<double>(std::fabs(want)));
        }
    }
    std::printf("%s: band %d, %d sub-steps, bound %s; against the exact step: banded %s, "
                "dense %s\n",
                cs.name.c_str(), b.p.band, b.p.substeps, sci(b.p.trunc_bound).c_str(),
                sci(eb / big).c_str(), sci(ed / big).c_str());
    if (substeps > 1) {
        check(b.p.substeps > 1, cs.name + ": a step this stiff takes sub-steps");
    } else if (substeps == 1) {
        check(b.p.substeps == 1 && b.p.trunc_bound <= 4 * 2.220446049250313e-16,
              cs.name + ": one step, bound at rounding level");
    }
    if (b.p.substeps == 1) {
        bound_holds(cs, b);
    }
    check(eb <= std::max(2.0 * ed, 1e-12 * big),
          cs.name + ": banded " + sci(eb / big) + " against dense " + sci(ed / big));
}

// n masses with inertia, stiffness, damping and friction drawn at random (log-uniform over
// a decade or more each), the stiffnesses then scaled so that the fastest shaft's
// h sqrt(c (1/I_prev + 1/I)) is omega_step: h w_max of the chain, about.
Case random_long(std::mt19937_64 &rng, int n, double step, double omega_step,
                 const std::string &name)
{
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    auto decades = [&](double lo, double hi) { return std::pow(10.0, lo + (hi - lo) * unit(rng)); };
    std::vector<sp_component_t> k(static_cast<size_t>(n));
    double fastest = 0.0;
    for (int i = 0; i < n; ++i) {
        sp_component_t &m = k[static_cast<size_t>(i)];
        m.inertia_kg_m2 = decades(-2.0, -0.5);
        m.stiffness_nm_rad = i == 0 ? 0.0 : decades(2.0, 4.0);
        m.damping_nms_rad = i == 0 ? 0.0 : decades(-2.0, 0.0);
        m.friction_nms_rad = decades(-3.0, -1.5);
        m.gear_ratio = 0.0;
        m.parent = 0;
        if (i > 0) {
            const double prev = k[static_cast<size_t>(i - 1)].inertia_kg_m2;
            fastest = std::max(fastest, step * std::sqrt(m.stiffness_nm_rad *
                                                         (1.0 / prev + 1.0 / m.inertia_kg_m2)));
        }
    }
    const double scale = (omega_step / fastest) * (omega_step / fastest);
    for (sp_component_t &m : k) {
        m.stiffness_nm_rad *= scale;
    }
    return Case{k, step, name};
}

// A branched gear train of n masses: a main line from the first mass, and at random
// points a side branch of one to `longest` masses off the main line's latest mass (a
// pinion, a pump, an auxiliary drive; one per main-line mass, beyond the first); every
// second shaft or so geared (either sign).
// Parameters as random_long, the stiffnesses scaled so that h w_max is about omega_step.
// Mass numbers follow the building order, so a branch's masses interleave with the main
// line's and the tree is not in a banded order as given.
Case random_train(std::mt19937_64 &rng, int n, double step, double omega_step, int longest,
                  const std::string &name)
{
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    auto decades = [&](double lo, double hi) { return std::pow(10.0, lo + (hi - lo) * unit(rng)); };
    std::uniform_int_distribution<int> length(1, longest);
    std::vector<sp_component_t> k(static_cast<size_t>(n));
    int main_tip = 1;  // 1-based mass number of the main line's end
    int branch_tip = 0;
    int branch_left = 0;
    int branch_root = 1;  // a main-line mass carries one branch at most
    for (int i = 0; i < n; ++i) {
        sp_component_t &m = k[static_cast<size_t>(i)];
        m.inertia_kg_m2 = decades(-2.0, -0.5);
        m.stiffness_nm_rad = i == 0 ? 0.0 : decades(2.0, 4.0);
        m.damping_nms_rad = i == 0 ? 0.0 : decades(-2.0, 0.0);
        m.friction_nms_rad = decades(-3.0, -1.5);
        m.gear_ratio = i > 0 && unit(rng) < 0.5
                           ? decades(-0.5, 0.6) * (unit(rng) < 0.5 ? -1.0 : 1.0)
                           : 0.0;
        m.parent = 0;
        if (i == 0) {
            continue;
        }
        if (branch_left > 0) {
            m.parent = branch_tip;
            branch_tip = i + 1;
            --branch_left;
        } else if (main_tip != branch_root && unit(rng) < 0.35) {
            branch_root = main_tip;
            m.parent = main_tip;
            branch_tip = i + 1;
            branch_left = length(rng) - 1;
        } else {
            m.parent = main_tip;
            main_tip = i + 1;
        }
    }
    double fastest = 0.0;
    for (int i = 1; i < n; ++i) {
        const sp_component_t &m = k[static_cast<size_t>(i)];
        const int parent = m.parent > 0 ? m.parent - 1 : i - 1;
        const double g = m.gear_ratio != 0.0 ? 1.0 / m.gear_ratio : 1.0;
        const double ip = k[static_cast<size_t>(parent)].inertia_kg_m2;
        fastest = std::max(fastest, step * std::sqrt(m.stiffness_nm_rad *
                                                     (g * g / ip + 1.0 / m.inertia_kg_m2)));
    }
    const double scale = (omega_step / fastest) * (omega_step / fastest);
    for (sp_component_t &m : k) {
        m.stiffness_nm_rad *= scale;
    }
    return Case{k, step, name};
}

// The kernel's order of a tree: a permutation of the masses whose shafts' two masses are
// at most SP_BAND_TREE_REACH positions apart, the parents as the order says.
void order_valid(const Case &cs, const sp_plant_t &p)
{
    const int n = static_cast<int>(cs.k.size());
    std::vector<int> pos(static_cast<size_t>(n), -1);
    bool perm = true;
    for (int q = 0; q < n; ++q) {
        const int i = p.order[q];
        perm = perm && i >= 0 && i < n && pos[static_cast<size_t>(i)] < 0;
        if (perm) {
            pos[static_cast<size_t>(i)] = q;
        }
    }
    check(perm, cs.name + ": the order is a permutation");
    if (!perm) {
        return;
    }
    int reach = 0;
    bool parents = true;
    for (int i = 0; i < n; ++i) {
        const int given = cs.k[static_cast<size_t>(i)].parent;
        const int parent = given > 0 ? given - 1 : i - 1;
        const int q = pos[static_cast<size_t>(i)];
        const int want = parent < 0 ? 0 : pos[static_cast<size_t>(parent)] + 1;
        parents = parents && p.order_parent[q] == want;
        if (parent >= 0) {
            reach = std::max(reach, std::abs(q - pos[static_cast<size_t>(parent)]));
        }
    }
    check(parents, cs.name + ": order_parent names each position's parent");
    check(reach <= SP_BAND_TREE_REACH, cs.name + ": reach " + std::to_string(reach));
    std::printf("%s: order reach %d\n", cs.name.c_str(), reach);
}

void tree(const Case &cs, int steps, bool expect_tight)
{
    const Plant b = make(cs, sp_kernel_banded);
    check(b.status == SP_OK && b.p.band_tree == 1, cs.name + ": a banded tree");
    if (b.status == SP_OK) {
        order_valid(cs, b.p);
    }
    one(cs, steps, expect_tight);
}

// Random stiff chains (h w_max 4 and 12) and gear trains (h w_max 4), generated here, and
// the very stiff uniform chain: every plan among them that takes sub-steps, its reported
// bound against the kernel's truncation error (bound_covers_kernel). The bound is at
// rounding level for all but the very stiff chain, whose bound (1.2e-13) is the
// squarings' growth in the max norm, far above what the band drops. Returns the plans
// that take sub-steps.
int substep_bounds()
{
    struct Sub {
        Case cs;
        bool tight;
    };
    std::vector<Sub> cases;
    cases.push_back(Sub{Case{uniform(40, 1e7), 1e-3, "very-stiff-40"}, false});
    std::mt19937_64 chain_rng(2026);
    for (int r = 0; r < 3; ++r) {
        cases.push_back(
            Sub{random_long(chain_rng, 48, 1e-3, 4.0, "random-48 h w_max 4, #" + std::to_string(r)),
                true});
    }
    for (int r = 0; r < 2; ++r) {
        cases.push_back(Sub{
            random_long(chain_rng, 48, 1e-3, 12.0, "random-48 h w_max 12, #" + std::to_string(r)),
            true});
    }
    std::mt19937_64 tree_rng(1993);
    for (int r = 0; r < 3; ++r) {
        cases.push_back(Sub{random_train(tree_rng, 40, 1e-3, 4.0, 2,
                                         "train-40 h w_max 4, #" + std::to_string(r)),
                            true});
    }
    int planned = 0;
    for (const Sub &sub : cases) {
        const Plant b = make(sub.cs, sp_kernel_banded);
        check(b.status == SP_OK && b.p.kernel == sp_kernel_banded, sub.cs.name + ": banded init");
        if (b.status != SP_OK || b.p.substeps <= 1) {
            continue;
        }
        ++planned;
        bound_covers_kernel(sub.cs, b.p, sub.tight);
    }
    return planned;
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
    against_exact(Case{uniform(40, 1e7), 1e-3, "very-stiff-40"}, 20000, 2);
    // Random long chains over 10^5 steps, from mild to stiff enough for sub-steps.
    std::mt19937_64 long_rng(2026);
    against_exact(random_long(long_rng, 56, 1e-3, 0.5, "random-56 h w_max 0.5"), 100000, 1);
    against_exact(random_long(long_rng, 56, 1e-3, 4.0, "random-56 h w_max 4"), 100000, 2);
    against_exact(random_long(long_rng, 48, 1e-3, 40.0, "random-48 h w_max 40"), 100000, 0);
    // A free shaft inside the chain: its twist is not a state, so the kernel's twists are
    // not the contiguous run after the speeds that most chains have.
    std::vector<sp_component_t> free_shaft = uniform(36, 850.0);
    free_shaft[17].stiffness_nm_rad = 0.0;
    free_shaft[17].damping_nms_rad = 0.0;
    one(Case{free_shaft, 1e-3, "free-shaft-36"}, 100000, true);
    buffer_independent(Case{uniform(40, 850.0), 1e-3, "aligned-40"}, 2000);
    buffer_independent(Case{free_shaft, 1e-3, "aligned-free-shaft-36"}, 2000);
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
    // Trees, in the kernel's order: random gear trains (main line and short branches,
    // numbered as built) against Eigen, the dense tree kernel over 10^5 steps, the bound
    // against Eigen's dropped part; then stiff ones against the exact step.
    std::mt19937_64 tree_rng(1993);
    for (int r = 0; r < 3; ++r) {
        tree(random_train(tree_rng, 40, 1e-3, 0.5, 1, "train-40 branches of 1, #" + std::to_string(r)),
             100000, true);
    }
    for (int r = 0; r < 2; ++r) {
        tree(random_train(tree_rng, 48, 1e-3, 1.0, 2, "train-48 branches of 2, #" + std::to_string(r)),
             100000, true);
    }
    // A mass on every main-line mass (a comb): the depth-first order has reach 2.
    std::vector<sp_component_t> comb = uniform(41, 850.0);
    for (size_t i = 1; i < comb.size(); ++i) {
        comb[i].parent = i % 2 == 1 ? static_cast<int>(i) : static_cast<int>(i) - 1;
        comb[i].gear_ratio = i % 4 == 0 ? 3.0 : (i % 4 == 3 ? -0.5 : 0.0);
    }
    tree(Case{comb, 1e-3, "comb-41"}, 100000, true);
    against_exact(random_train(tree_rng, 40, 1e-3, 4.0, 2, "train-40 h w_max 4"), 100000, 0);
    against_exact(random_train(tree_rng, 40, 1e-3, 0.5, 1, "train-40 h w_max 0.5"), 100000, 1);
    {
        const Case tc = random_train(tree_rng, 40, 1e-3, 0.5, 2, "aligned-train-40");
        buffer_independent(tc, 2000);
    }
    // A star (every mass on the first): no order brings it within SP_BAND_TREE_REACH.
    std::vector<sp_component_t> star = uniform(20, 850.0);
    for (size_t i = 1; i < star.size(); ++i) {
        star[i].parent = 1;
    }
    sp_plant_t sp;
    {
        const int n = static_cast<int>(star.size());
        const size_t cl = static_cast<size_t>(SP_COEFF_LEN(n) + SP_BAND_COEFF_LEN(n));
        const size_t wl = static_cast<size_t>(SP_WORK_LEN(n) + SP_BAND_WORK_LEN(n));
        std::vector<sp_real_t> coeff(cl);
        std::vector<double> work(wl);
        const Case sc{star, 1e-3, "star"};
        const sp_chain_t chain = as_chain(sc);
        sp_diag_t diag = {0, sp_param_none};
        const int st = sp_plant_init_kernel(&sp, &chain, 1e-3, sp_method_zoh, sp_kernel_banded,
                                            coeff.data(), cl, work.data(), wl, &diag);
        check(st == SP_ERR_ARGUMENT && diag.param == sp_param_parent,
              "a star is refused a banded kernel, naming the parents");
    }
    const Plant sa = make(Case{star, 1e-3, "star"}, sp_kernel_auto);
    check(sa.status == SP_OK && sa.p.kernel == sp_kernel_dense, "auto keeps a star dense");
    const Plant ta = make(random_train(tree_rng, 64, 1e-3, 0.5, 1, "auto-train-64"), sp_kernel_auto);
    check(ta.status == SP_OK && ta.p.kernel == sp_kernel_banded && ta.p.band_tree == 1,
          "auto chooses banded for a 64-mass gear train");

    // Plans with sub-steps (a stiff tree among them): the bound against the kernel's
    // truncation.
    check(substep_bounds() >= 5, "at least five of the sub-step cases take sub-steps");

    mat_err.report();
    run_err.report();
    std::printf("band_test: %d failures\n", failures());
    return failures() == 0 ? 0 : 1;
}
