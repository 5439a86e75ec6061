// sp_expm and sp_expm_minus_identity against Eigen's matrix exponential in long double.
//
// The tolerance is 1e-12 relative (norm-wise), or ten times the error of Eigen's own
// double-precision exponential on the same matrix where that is larger: exp is
// ill-conditioned for large or stiff A (condition number at least ||A||), and no double
// algorithm can beat that; a method is then judged against the standard one.
//
// exp(A) - I is checked against A * phi1(A), phi1(A) = sum A^k / (k+1)!, read from the
// top-right block of Eigen's exp([[A, I], [0, 0]]): that keeps full relative accuracy for
// small A, where exp(A) - I formed in any finite precision would not.
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <unsupported/Eigen/MatrixFunctions>

#include "check.hpp"
#include "sixpole/sixpole.h"

using namespace sptest;

namespace {

std::mt19937_64 rng(20260613);

MatD gaussian(int n)
{
    std::normal_distribution<double> g(0.0, 1.0);
    MatD a(n, n);
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
            a(i, j) = g(rng);
        }
    }
    return a;
}

MatD scaled_to(const MatD &a, double norm1)
{
    const double now = a.cwiseAbs().colwise().sum().maxCoeff();
    return a * (norm1 / now);
}

MatD orthogonal(int n)
{
    Eigen::HouseholderQR<MatD> qr(gaussian(n));
    return qr.householderQ();
}

// Exact reference values in long double.
MatL exp_ref(const MatD &a)
{
    const MatL al = a.cast<ld>();
    return al.exp();
}

MatL expm1_ref(const MatD &a)
{
    const int n = static_cast<int>(a.rows());
    MatL big = MatL::Zero(2 * n, 2 * n);
    big.topLeftCorner(n, n) = a.cast<ld>();
    big.topRightCorner(n, n) = MatL::Identity(n, n);
    const MatL e = big.exp();
    return a.cast<ld>() * e.topRightCorner(n, n);
}

struct Result {
    int status;
    MatD out;
};

Result lib_expm(const MatD &a, bool minus_identity)
{
    const int n = static_cast<int>(a.rows());
    std::vector<double> work(static_cast<size_t>(SP_EXPM_WORK_LEN(n)));
    Result r{0, MatD(n, n)};
    r.status = minus_identity ? sp_expm_minus_identity(n, a.data(), r.out.data(), work.data(),
                                                       work.size())
                              : sp_expm(n, a.data(), r.out.data(), work.data(), work.size());
    return r;
}

const double tol = 1e-12;
Worst exp_err("sp_expm vs Eigen exp", 1.0);
Worst expm1_err("sp_expm_minus_identity vs A phi1(A)", 1.0);
Worst exp_eigen("(Eigen double exp, for scale)", 1.0);

// Eigen's double-precision exp(A) and A phi1(A), the baseline accuracy.
MatD eigen_double_exp(const MatD &a)
{
    const Eigen::MatrixXd ad = a;
    return MatD(ad.exp());
}

MatD eigen_double_expm1(const MatD &a)
{
    const int n = static_cast<int>(a.rows());
    Eigen::MatrixXd big = Eigen::MatrixXd::Zero(2 * n, 2 * n);
    big.topLeftCorner(n, n) = a;
    big.topRightCorner(n, n) = Eigen::MatrixXd::Identity(n, n);
    const Eigen::MatrixXd e = big.exp();
    return MatD(a * e.topRightCorner(n, n));
}

void compare(const MatD &a, const std::string &name)
{
    const Result e = lib_expm(a, false);
    const Result f = lib_expm(a, true);
    check(e.status == SP_OK, name + ": sp_expm status " + std::to_string(e.status));
    check(f.status == SP_OK, name + ": sp_expm_minus_identity status " +
                                 std::to_string(f.status));
    const MatL want_e = exp_ref(a);
    const MatL want_f = expm1_ref(a);
    const double base_e = rel_error(eigen_double_exp(a), want_e);
    const double base_f = rel_error(eigen_double_expm1(a), want_f);
    exp_eigen.add(base_e, name);
    // Errors are reported as multiples of the case's tolerance, so 1 is the limit.
    if (e.status == SP_OK) {
        const double err = rel_error(e.out, want_e);
        exp_err.add(err / std::max(tol, 10.0 * base_e), name + " (error " + sci(err) + ")");
    }
    if (f.status == SP_OK) {
        const double err = rel_error(f.out, want_f);
        expm1_err.add(err / std::max(tol, 10.0 * base_f), name + " (error " + sci(err) + ")");
    }
}

void random_matrices()
{
    const int sizes[] = {1, 2, 3, 5, 8, 17, 40, 64, 129, 200};
    const double norms[] = {1e-10, 1e-5, 1e-2, 0.2, 0.9, 2.0, 5.0, 30.0, 200.0};
    for (int n : sizes) {
        for (double nrm : norms) {
            if (n >= 129 && !(nrm == 1e-5 || nrm == 2.0 || nrm == 200.0)) {
                continue;
            }
            compare(scaled_to(gaussian(n), nrm), "gaussian n=" + std::to_string(n) +
                                                      " |A|=" + sci(nrm));
        }
    }
}

// Widely spread negative real eigenvalues under an orthogonal change of basis.
void stiff_matrices()
{
    const int sizes[] = {2, 6, 20, 64, 150};
    const double spread[] = {1e3, 1e6};
    for (int n : sizes) {
        for (double s : spread) {
            const MatD q = orthogonal(n);
            Eigen::VectorXd lam(n);
            for (int i = 0; i < n; ++i) {
                lam(i) = -std::pow(s, n == 1 ? 0.0 : static_cast<double>(i) / (n - 1));
            }
            const MatD a = q * lam.asDiagonal() * q.transpose();
            compare(a, "stiff n=" + std::to_string(n) + " spread=" + sci(s));
        }
    }
    // A lightly damped oscillator next to a fast decay, non-normal.
    MatD a(3, 3);
    a << -1e-4, 300.0, 0.0, -300.0, -1e-4, 50.0, 0.0, 0.0, -5e4;
    compare(a * 1e-3, "oscillator + fast decay");
}

void nilpotent_matrices()
{
    const int sizes[] = {2, 5, 12, 30, 64};
    for (int n : sizes) {
        MatD a = gaussian(n).triangularView<Eigen::StrictlyUpper>();
        compare(a, "nilpotent n=" + std::to_string(n));
        compare(a * 1e-6, "small nilpotent n=" + std::to_string(n));
    }
    MatD jordan = MatD::Zero(6, 6);
    for (int i = 0; i < 5; ++i) {
        jordan(i, i + 1) = 1.0;
    }
    compare(jordan, "jordan block 6");
}

void singular_matrices()
{
    const int sizes[] = {3, 10, 50, 120};
    for (int n : sizes) {
        const MatD low = gaussian(n).leftCols(n / 2) * gaussian(n).topRows(n / 2) / n;
        compare(low, "rank n/2 n=" + std::to_string(n));
        compare(low * 40.0, "rank n/2 large n=" + std::to_string(n));
    }
    // The augmented matrix of a free two-mass chain: a zero row block and a rigid-body
    // mode, exactly what discretisation feeds the exponential.
    MatD aug = MatD::Zero(6, 6);
    aug(0, 0) = -0.35 / 0.012;
    aug(0, 1) = 0.35 / 0.012;
    aug(0, 2) = 850.0 / 0.012;
    aug(0, 3) = 1.0 / 0.012;
    aug(1, 0) = 0.35 / 0.030;
    aug(1, 1) = -0.35 / 0.030;
    aug(1, 2) = -850.0 / 0.030;
    aug(1, 4) = 1.0 / 0.030;
    aug(2, 0) = 1.0;
    aug(2, 1) = -1.0;
    compare(aug * 1e-3, "free two-mass augmented");
    compare(MatD::Zero(4, 4), "zero 4x4");
}

void exact_cases()
{
    // A diagonal matrix: exp and expm1 of each entry.
    const double d[] = {-700.0, -20.0, -1e-9, 0.0, 1e-14, 0.3, 25.0};
    const int n = 7;
    MatD a = MatD::Zero(n, n);
    for (int i = 0; i < n; ++i) {
        a(i, i) = d[i];
    }
    const Result e = lib_expm(a, false);
    const Result f = lib_expm(a, true);
    double worst = 0.0;
    for (int i = 0; i < n; ++i) {
        const double ref_e = std::exp(d[i]);
        const double ref_f = std::expm1(d[i]);
        worst = std::fmax(worst, std::fabs(e.out(i, i) - ref_e) / ref_e);
        if (ref_f != 0.0) {
            worst = std::fmax(worst, std::fabs(f.out(i, i) - ref_f) / std::fabs(ref_f));
        } else {
            check(f.out(i, i) == 0.0, "expm1 of a zero entry is not zero");
        }
    }
    // The -700 entry sets the scaling: exp(A / 2^8) is squared 8 times, and each squaring
    // doubles the relative error of every entry and adds a rounding of its own, so a few
    // times 2^8 ulps is the algorithm's bound here (exp(-700) alone has a condition number
    // of 700).
    check(worst < 4.0 * 256.0 * 2.3e-16, "diagonal entries: relative error " + sci(worst));
    check(e.out.isDiagonal(0.0) || (e.out - MatD(e.out.diagonal().asDiagonal())).norm() == 0.0,
          "exp of a diagonal matrix has off-diagonal entries");
    std::printf("%-34s worst %.3e\n", "diagonal vs std::exp/expm1", worst);

    // 2x2 rotation generator: exp = [[cos, sin], [-sin, cos]].
    MatD r(2, 2);
    r << 0.0, 2.5, -2.5, 0.0;
    const Result rot = lib_expm(r, false);
    MatL want(2, 2);
    want << std::cos(2.5L), std::sin(2.5L), -std::sin(2.5L), std::cos(2.5L);
    check(rel_error(rot.out, want) < 1e-14, "rotation: " + sci(rel_error(rot.out, want)));
}

void errors()
{
    std::vector<double> work(static_cast<size_t>(SP_EXPM_WORK_LEN(3)));
    MatD a = MatD::Identity(3, 3);
    MatD out(3, 3);
    a(1, 2) = NAN;
    check(sp_expm(3, a.data(), out.data(), work.data(), work.size()) == SP_ERR_NUMERIC,
          "NaN input is not SP_ERR_NUMERIC");
    a(1, 2) = INFINITY;
    check(sp_expm_minus_identity(3, a.data(), out.data(), work.data(), work.size()) ==
              SP_ERR_NUMERIC,
          "infinite input is not SP_ERR_NUMERIC");
    a = MatD::Identity(3, 3) * 1e5;
    check(sp_expm(3, a.data(), out.data(), work.data(), work.size()) == SP_ERR_NUMERIC,
          "overflow (exp(1e5)) is not SP_ERR_NUMERIC");
    a = MatD::Identity(3, 3);
    check(sp_expm(0, a.data(), out.data(), work.data(), work.size()) == SP_ERR_ARGUMENT,
          "n = 0 is not SP_ERR_ARGUMENT");
    check(sp_expm(3, nullptr, out.data(), work.data(), work.size()) == SP_ERR_ARGUMENT,
          "null input is not SP_ERR_ARGUMENT");
    check(sp_expm(3, a.data(), out.data(), work.data(), work.size() - 1) < 0,
          "a short workspace is accepted");
}

}  // namespace

int main()
{
    random_matrices();
    stiff_matrices();
    nilpotent_matrices();
    singular_matrices();
    exact_cases();
    errors();
    std::printf("errors below in units of each case's tolerance, max(1e-12, 10 x Eigen double)\n");
    exp_err.report();
    expm1_err.report();
    exp_eigen.report();
    return finish("expm_test");
}
