// The library's eigenvalue routine (sp_eig_hessenberg, behind sp_plant_check_poles)
// against Eigen's EigenSolver in long double and against spectra known by construction,
// on random and adversarial matrices:
// - random dense matrices, n = 1 .. 24;
// - the same under a badly scaling diagonal similarity by powers of two (exact, so the
//   spectrum is that of the unscaled matrix): what balancing is for;
// - defective matrices S J S^-1 with Jordan blocks of order 2 and 3 (eigenvalues known;
//   a perturbation of eps moves them by eps^(1/m));
// - clustered spectra Q diag(1 + k 1e-10) Q^T (normal, so well conditioned);
// - zero matrices, nilpotent shifts, triangular matrices with repeated diagonals;
// - companion matrices of polynomials with known roots, among them z^n - 1, whose
//   companion matrix is a cyclic permutation (the Francis shifts stall on it and the
//   exceptional shifts must break the cycle);
// - scaled by 1e-140 and 1e140 (no overflow in the squares of the shift polynomial).
// Each computed eigenvalue must also have a small backward error,
// sigma_min(A - lambda I) <= 64 n eps ||A||_F, which holds however ill-conditioned the
// eigenvalue is; and conjugate pairs must come adjacent with the positive part first.
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>

#include "check.hpp"

extern "C" {
#include "internal.h"
}

using namespace sptest;

namespace {

typedef std::complex<ld> cld;
typedef Eigen::Matrix<cld, Eigen::Dynamic, Eigen::Dynamic> MatC;

std::mt19937_64 rng(0xe16e5);
const double eps = std::numeric_limits<double>::epsilon();

Worst eig_err("eigenvalues vs reference (rel. ||A||_F)", 1.0);
Worst backward_err("backward error sigma_min / ||A||_F", 1.0);

MatL random_matrix(int n, ld lo = -1, ld hi = 1)
{
    std::uniform_real_distribution<double> u(static_cast<double>(lo), static_cast<double>(hi));
    MatL a(n, n);
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
            a(i, j) = static_cast<ld>(u(rng));
        }
    }
    return a;
}

MatL random_orthogonal(int n)
{
    Eigen::HouseholderQR<MatL> qr(random_matrix(n));
    return qr.householderQ() * MatL::Identity(n, n);
}

// The entries as doubles: the matrix the routine is given, and the one every reference
// refers to.
MatL rounded(const MatL &a)
{
    MatL r(a.rows(), a.cols());
    for (int i = 0; i < a.rows(); ++i) {
        for (int j = 0; j < a.cols(); ++j) {
            r(i, j) = static_cast<ld>(static_cast<double>(a(i, j)));
        }
    }
    return r;
}

std::vector<cld> eigen_reference(const MatL &a)
{
    Eigen::EigenSolver<MatL> es(a, false);
    check(es.info() == Eigen::Success, "EigenSolver did not converge");
    std::vector<cld> out;
    for (int i = 0; i < a.rows(); ++i) {
        out.push_back(es.eigenvalues()(i));
    }
    return out;
}

// Runs sp_eig_hessenberg on a (as doubles) and checks it against the reference spectrum
// `want`: each computed eigenvalue is paired with the nearest unused reference value and
// must lie within tol ||A||_F of it.
void compare(const std::string &name, const MatL &a, const std::vector<cld> &want, double tol)
{
    const int n = static_cast<int>(a.rows());
    std::vector<double> m(static_cast<size_t>(n * n));
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
            m[static_cast<size_t>(i * n + j)] = static_cast<double>(a(i, j));
        }
    }
    std::vector<double> wr(static_cast<size_t>(n)), wi(static_cast<size_t>(n));
    const int st = sp_eig_hessenberg(n, m.data(), wr.data(), wi.data());
    check(st == SP_OK, name + ": sp_eig_hessenberg status " + std::to_string(st));
    if (st != SP_OK) {
        return;
    }
    const ld norm = std::max(a.norm(), static_cast<ld>(std::numeric_limits<double>::min()));
    for (int i = 0; i < n; ++i) {
        const size_t ui = static_cast<size_t>(i);
        if (wi[ui] > 0.0) {
            const bool pair = i + 1 < n && wr[ui + 1] == wr[ui] && wi[ui + 1] == -wi[ui];
            check(pair, name + ": eigenvalue " + std::to_string(i) +
                            " has no conjugate after it");
        } else if (wi[ui] < 0.0) {
            check(i > 0 && wi[ui - 1] == -wi[ui],
                  name + ": negative imaginary part without its pair before it");
        }
    }
    std::vector<bool> used(want.size(), false);
    double worst = 0.0;
    double worst_back = 0.0;
    for (int i = 0; i < n; ++i) {
        const cld got(static_cast<ld>(wr[static_cast<size_t>(i)]),
                      static_cast<ld>(wi[static_cast<size_t>(i)]));
        size_t best = want.size();
        ld dist = 0;
        for (size_t k = 0; k < want.size(); ++k) {
            const ld d = std::abs(got - want[k]);
            if (!used[k] && (best == want.size() || d < dist)) {
                best = k;
                dist = d;
            }
        }
        if (best < want.size()) {
            used[best] = true;
        }
        worst = std::max(worst, static_cast<double>(dist / norm));
        MatC shifted = a.cast<cld>();
        for (int k = 0; k < n; ++k) {
            shifted(k, k) -= got;
        }
        Eigen::JacobiSVD<MatC> svd(shifted);
        const ld smin = svd.singularValues()(n - 1);
        worst_back = std::max(worst_back, static_cast<double>(smin / norm));
    }
    eig_err.add(tol > 0.0 ? worst / tol : (worst > 0.0 ? worst / eps : 0.0), name);
    backward_err.add(worst_back / (64.0 * n * eps), name);
}

void compare_with_eigen(const std::string &name, const MatL &a, double tol)
{
    const MatL r = rounded(a);
    compare(name, r, eigen_reference(r), tol);
}

// A matrix with the given spectrum as a real block-diagonal form (2x2 rotation-scaling
// blocks for complex pairs) and Jordan blocks of order `jordan` on the real ones, moved by
// a random well-conditioned similarity.
MatL similar_to(const std::vector<cld> &spectrum, int jordan, MatL *s_out = nullptr)
{
    const int n = static_cast<int>(spectrum.size());
    MatL j = MatL::Zero(n, n);
    int run = 0;
    for (int i = 0; i < n; ++i) {
        const cld z = spectrum[static_cast<size_t>(i)];
        if (z.imag() > 0 && i + 1 < n) {
            j(i, i) = j(i + 1, i + 1) = z.real();
            j(i, i + 1) = z.imag();
            j(i + 1, i) = -z.imag();
            ++i;
            run = 0;
            continue;
        }
        j(i, i) = z.real();
        if (run > 0 && run < jordan &&
            spectrum[static_cast<size_t>(i - 1)] == z) {
            j(i - 1, i) = 1;
            ++run;
        } else {
            run = 1;
        }
    }
    // Orthogonal times a mildly graded diagonal: condition number 4.
    MatL s = random_orthogonal(n);
    for (int i = 0; i < n; ++i) {
        s.col(i) *= 1 + 3 * static_cast<ld>(i) / std::max(n - 1, 1);
    }
    if (s_out != nullptr) {
        *s_out = s;
    }
    return s * j * s.inverse();
}

void random_cases()
{
    for (int n = 1; n <= 24; ++n) {
        for (int rep = 0; rep < 6; ++rep) {
            compare_with_eigen("random n=" + std::to_string(n), random_matrix(n), 1e-11);
        }
    }
}

void badly_scaled_cases()
{
    std::uniform_int_distribution<int> ex(-30, 30);
    for (int n = 2; n <= 12; ++n) {
        for (int rep = 0; rep < 4; ++rep) {
            const MatL a = rounded(random_matrix(n));
            MatL scaled = a;
            for (int i = 0; i < n; ++i) {
                const ld f = std::ldexp(static_cast<ld>(1), ex(rng));
                scaled.row(i) *= f;
                scaled.col(i) /= f;
            }
            // Exact in binary: the spectrum is that of a, whose norm sets the accuracy.
            const std::vector<cld> want = eigen_reference(a);
            const ld ratio = scaled.norm() / a.norm();
            compare("scaled n=" + std::to_string(n), scaled, want,
                    1e-11 / static_cast<double>(ratio));
        }
    }
}

void defective_cases()
{
    // Jordan blocks of order m: perturbations of eps move them by eps^(1/m) (times a
    // conditioning factor of the similarity).
    for (int m = 2; m <= 3; ++m) {
        for (int rep = 0; rep < 8; ++rep) {
            std::vector<cld> spec;
            const ld base = static_cast<ld>(rep) / 4 - 1;
            for (int k = 0; k < m; ++k) {
                spec.push_back(cld(base, 0));
            }
            spec.push_back(cld(0.3L, 0.7L));
            spec.push_back(cld(0.3L, -0.7L));
            for (int k = 0; k < m; ++k) {
                spec.push_back(cld(2, 0));
            }
            const MatL a = rounded(similar_to(spec, m));
            compare("defective m=" + std::to_string(m), a, spec,
                    1e3 * std::pow(eps, 1.0 / m));
            compare_with_eigen("defective m=" + std::to_string(m) + " vs Eigen", a,
                               2e3 * std::pow(eps, 1.0 / m));
        }
    }
}

void clustered_cases()
{
    for (int n = 3; n <= 16; n += 3) {
        std::vector<cld> spec;
        MatL d = MatL::Zero(n, n);
        for (int k = 0; k < n; ++k) {
            spec.push_back(cld(1 + static_cast<ld>(k) * 1e-10L, 0));
            d(k, k) = spec.back().real();
        }
        const MatL q = random_orthogonal(n);
        // Normal, so each eigenvalue moves by at most the size of the rounding.
        compare("clustered n=" + std::to_string(n), rounded(q * d * q.transpose()), spec, 1e-13);
        std::vector<cld> pairs;
        for (int k = 0; k + 1 < n; k += 2) {
            pairs.push_back(cld(-0.5L, 1 + static_cast<ld>(k) * 1e-9L));
            pairs.push_back(std::conj(pairs.back()));
        }
        if (n % 2 == 1) {
            pairs.push_back(cld(-0.5L, 0));
        }
        compare("clustered pairs n=" + std::to_string(n), rounded(similar_to(pairs, 1)), pairs,
                1e-12);
    }
}

void structured_cases()
{
    for (int n = 1; n <= 10; ++n) {
        const std::string sn = " n=" + std::to_string(n);
        compare("zero" + sn, MatL::Zero(n, n), std::vector<cld>(static_cast<size_t>(n)), 0.0);
        MatL shift = MatL::Zero(n, n);
        for (int i = 0; i + 1 < n; ++i) {
            shift(i, i + 1) = 1;
        }
        compare("nilpotent shift" + sn, shift, std::vector<cld>(static_cast<size_t>(n)), 1e-300);
        MatL tri = random_matrix(n).triangularView<Eigen::Upper>();
        std::vector<cld> diag;
        for (int i = 0; i < n; ++i) {
            tri(i, i) = i % 2 == 0 ? 0.5L : -0.25L;
            diag.push_back(cld(tri(i, i), 0));
        }
        compare("triangular repeated" + sn, rounded(tri), diag, 1e-15);
        compare("identity" + sn, MatL::Identity(n, n), std::vector<cld>(static_cast<size_t>(n), 1),
                1e-15);
    }
}

// Companion matrix of the monic polynomial with the given roots (coefficients formed in
// long double; the matrix is then rounded).
MatL companion(const std::vector<cld> &roots)
{
    const int n = static_cast<int>(roots.size());
    std::vector<cld> c(1, cld(1, 0));
    for (const cld &r : roots) {
        std::vector<cld> next(c.size() + 1, cld(0, 0));
        for (size_t k = 0; k < c.size(); ++k) {
            next[k + 1] += c[k];
            next[k] -= r * c[k];
        }
        c = next;
    }
    MatL a = MatL::Zero(n, n);
    for (int i = 1; i < n; ++i) {
        a(i, i - 1) = 1;
    }
    for (int i = 0; i < n; ++i) {
        a(i, n - 1) = -c[static_cast<size_t>(i)].real();
    }
    return a;
}

void companion_cases()
{
    const ld pi = 3.141592653589793238462643383279502884L;
    for (int n = 2; n <= 16; ++n) {
        std::vector<cld> unity;
        for (int k = 0; k < n; ++k) {
            unity.push_back(std::polar(static_cast<ld>(1), 2 * pi * k / n));
        }
        const MatL cyc = companion(unity);
        compare("cyclic permutation n=" + std::to_string(n), rounded(cyc), unity, 1e-13);
    }
    for (int n = 2; n <= 8; ++n) {
        std::vector<cld> ints;
        for (int k = 1; k <= n; ++k) {
            ints.push_back(cld(k, 0));
        }
        // Roots 1..n of a companion matrix are ill-conditioned (growing fast with n).
        compare_with_eigen("companion 1..n n=" + std::to_string(n), companion(ints), 1e-7);
    }
    for (int rep = 0; rep < 10; ++rep) {
        std::uniform_real_distribution<double> u(-1, 1);
        std::vector<cld> roots;
        const int pairs = 1 + rep % 4;
        for (int k = 0; k < pairs; ++k) {
            const cld z(static_cast<ld>(u(rng)), static_cast<ld>(std::fabs(u(rng))) + 0.1L);
            roots.push_back(z);
            roots.push_back(std::conj(z));
        }
        roots.push_back(cld(static_cast<ld>(u(rng)), 0));
        compare_with_eigen("companion random roots", companion(roots), 1e-9);
    }
}

void extreme_scale_cases()
{
    for (int n = 2; n <= 10; n += 4) {
        const MatL a = rounded(random_matrix(n));
        for (const ld f : {1e-140L, 1e140L}) {
            compare_with_eigen("scale " + sci(static_cast<double>(f)) + " n=" + std::to_string(n),
                               a * f, 1e-11);
        }
    }
}

void failure_cases()
{
    double m[4] = {1.0, std::numeric_limits<double>::quiet_NaN(), 0.0, 1.0};
    double wr[2], wi[2];
    check(sp_eig_hessenberg(2, m, wr, wi) == SP_ERR_NUMERIC, "NaN entry not reported");
    double inf[1] = {std::numeric_limits<double>::infinity()};
    check(sp_eig_hessenberg(1, inf, wr, wi) == SP_ERR_NUMERIC, "infinite entry not reported");
    check(sp_eig_hessenberg(0, m, wr, wi) == SP_ERR_ARGUMENT, "n = 0 accepted");
    check(sp_eig_hessenberg(2, m, nullptr, wi) == SP_ERR_ARGUMENT, "NULL wr accepted");
}

}  // namespace

int main()
{
    random_cases();
    badly_scaled_cases();
    defective_cases();
    clustered_cases();
    structured_cases();
    companion_cases();
    extreme_scale_cases();
    failure_cases();
    eig_err.report();
    backward_err.report();
    return finish("eigen_eig");
}
