// A minimal check harness for the Eigen comparison tests: each failed check prints what
// was compared and by how much, and the process exit status counts the failures.
#ifndef SIXPOLE_TESTS_EIGEN_CHECK_HPP
#define SIXPOLE_TESTS_EIGEN_CHECK_HPP

#include <cstdio>
#include <string>

#include <Eigen/Dense>

namespace sptest {

typedef long double ld;
typedef Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> MatD;
typedef Eigen::Matrix<ld, Eigen::Dynamic, Eigen::Dynamic> MatL;

inline int &failures()
{
    static int count = 0;
    return count;
}

inline std::string sci(double v)
{
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3e", v);
    return buf;
}

inline void check(bool ok, const std::string &what)
{
    if (!ok) {
        ++failures();
        std::printf("FAIL %s\n", what.c_str());
    }
}

// ||got - want||_F / ||want||_F, or the absolute norm when want is zero.
inline double rel_error(const MatD &got, const MatL &want)
{
    const MatL diff = got.cast<ld>() - want;
    const ld scale = want.norm();
    const ld err = scale > 0 ? diff.norm() / scale : diff.norm();
    return static_cast<double>(err);
}

// Tracks the worst value of a measured error and reports it at the end, so a run shows
// the margin against each tolerance and not only pass or fail.
struct Worst {
    const char *name;
    double tol;
    double worst;
    std::string where;

    Worst(const char *n, double t) : name(n), tol(t), worst(0.0), where() {}

    void add(double err, const std::string &case_name)
    {
        check(err <= tol, std::string(name) + " " + case_name + ": error " + sci(err) + " > " +
                              sci(tol));
        if (!(err <= worst)) {
            worst = err;
            where = case_name;
        }
    }

    void report() const
    {
        std::printf("%-34s worst %.3e (tolerance %.1e) at %s\n", name, worst, tol,
                    where.c_str());
    }
};

inline int finish(const char *test)
{
    if (failures() != 0) {
        std::printf("%s: %d check(s) failed\n", test, failures());
        return 1;
    }
    std::printf("%s: all checks passed\n", test);
    return 0;
}

}  // namespace sptest

#endif
