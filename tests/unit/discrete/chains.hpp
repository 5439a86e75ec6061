// Random chains and the test's own reading of the chain model (shared/notes/model.md),
// written from the component equations and not from the library's sp_chain_model:
//   I_i w_i' = M_i - M_{i+1} + tau_i - d_i w_i,  M_i = c_i phi_i + b_i (w_{i-1} - w_i),
//   phi_i' = w_{i-1} - w_i (a state only where c_i > 0), M_{n+1} = 0, w_0 an input;
// with gears and parents, shaft i is driven by its parent p(i) at g_i = 1 / r_i of its
// speed and the parent feels g_i M_i:
//   I_i w_i' = M_i - sum_{j: p(j) = i} g_j M_j + tau_i - d_i w_i,
//   M_i = c_i phi_i + b_i (g_i w_p(i) - w_i),  phi_i' = g_i w_p(i) - w_i.
#ifndef SIXPOLE_TESTS_EIGEN_CHAINS_HPP
#define SIXPOLE_TESTS_EIGEN_CHAINS_HPP

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "check.hpp"
#include "sixpole/sixpole.h"

namespace sptest {

struct Model {
    MatL a, b, c, d;  // x' = A x + B u, y = C x + D u
};

// Rows over the stacked vector [x; u] for the signals of the chain.
inline Model own_model(const std::vector<sp_component_t> &k)
{
    const int n = static_cast<int>(k.size());
    std::vector<int> twist(static_cast<size_t>(n), -1);
    int nx = n;
    for (int i = 0; i < n; ++i) {
        if (k[static_cast<size_t>(i)].stiffness_nm_rad > 0.0) {
            twist[static_cast<size_t>(i)] = nx++;
        }
    }
    const int nu = n + 1;
    const int cols = nx + nu;
    typedef Eigen::Matrix<ld, 1, Eigen::Dynamic> Row;
    auto speed = [&](int i) {  // i = 0 is the speed source w_0
        Row r = Row::Zero(cols);
        r(i == 0 ? nx + n : i - 1) = 1;
        return r;
    };
    auto parent = [&](int i) {  // 1-based; 0 is the source
        const int given = k[static_cast<size_t>(i - 1)].parent;
        return given > 0 ? given : i - 1;
    };
    auto ratio = [&](int i) {
        const double r = k[static_cast<size_t>(i - 1)].gear_ratio;
        return r > 0.0 || r < 0.0 ? static_cast<ld>(r) : static_cast<ld>(1);
    };
    auto drive = [&](int i) { return Row(speed(parent(i)) / ratio(i)); };
    auto elastic = [&](int i) {
        Row r = Row::Zero(cols);
        if (twist[static_cast<size_t>(i - 1)] >= 0) {
            r(twist[static_cast<size_t>(i - 1)]) = k[static_cast<size_t>(i - 1)].stiffness_nm_rad;
        }
        return r;
    };
    auto shaft = [&](int i) {
        if (i > n) {
            return Row(Row::Zero(cols));
        }
        return Row(elastic(i) + static_cast<ld>(k[static_cast<size_t>(i - 1)].damping_nms_rad) *
                                    (drive(i) - speed(i)));
    };
    MatL deriv = MatL::Zero(nx, cols);
    for (int i = 1; i <= n; ++i) {
        const sp_component_t &m = k[static_cast<size_t>(i - 1)];
        Row torque = Row::Zero(cols);
        torque(nx + i - 1) = 1;
        Row children = Row::Zero(cols);
        for (int j = i + 1; j <= n; ++j) {
            if (parent(j) == i) {
                children += shaft(j) / ratio(j);
            }
        }
        deriv.row(i - 1) = (shaft(i) - children + torque -
                            static_cast<ld>(m.friction_nms_rad) * speed(i)) /
                           static_cast<ld>(m.inertia_kg_m2);
        if (twist[static_cast<size_t>(i - 1)] >= 0) {
            deriv.row(twist[static_cast<size_t>(i - 1)]) = drive(i) - speed(i);
        }
    }
    MatL out(3 * n, cols);
    for (int i = 1; i <= n; ++i) {
        out.row(i - 1) = speed(i);
        out.row(n + i - 1) = shaft(i);
        out.row(2 * n + i - 1) = elastic(i);
    }
    Model m;
    m.a = deriv.leftCols(nx);
    m.b = deriv.rightCols(nu);
    m.c = out.leftCols(nx);
    m.d = out.rightCols(nu);
    return m;
}

enum Kind { stiff, light, grounded, free_end, frictionless, dampers, mixed, undamped, kind_count };

inline const char *kind_name(int kind)
{
    static const char *const names[] = {"stiff", "light", "grounded", "free", "frictionless",
                                        "dampers", "mixed", "undamped"};
    return names[kind];
}

struct Case {
    std::vector<sp_component_t> k;
    double step;
    std::string name;
};

inline double log_uniform(std::mt19937_64 &rng, double lo, double hi)
{
    std::uniform_real_distribution<double> u(std::log10(lo), std::log10(hi));
    return std::pow(10.0, u(rng));
}

// A random n-mass chain of a kind; shafts get a mode of omega T in a range that depends
// on the kind, so the step relative to the dynamics is what varies.
inline Case random_case(std::mt19937_64 &rng, int n, int kind)
{
    Case cs;
    cs.step = log_uniform(rng, 1e-5, 5e-3);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    std::vector<double> inertia(static_cast<size_t>(n));
    for (double &v : inertia) {
        v = log_uniform(rng, 1e-3, 1.0);
    }
    for (int i = 0; i < n; ++i) {
        const double ii = inertia[static_cast<size_t>(i)];
        const double ired = i == 0 ? ii : ii * inertia[static_cast<size_t>(i - 1)] /
                                              (ii + inertia[static_cast<size_t>(i - 1)]);
        double omega_t = log_uniform(rng, 0.01, 3.0);
        double zeta = log_uniform(rng, 1e-3, 0.3);
        if (kind == stiff) {
            omega_t = log_uniform(rng, 1.0, 30.0);
            zeta = log_uniform(rng, 0.05, 0.5);
        } else if (kind == light) {
            omega_t = log_uniform(rng, 0.01, 1.0);
            zeta = log_uniform(rng, 1e-5, 1e-2);
        }
        const double omega = omega_t / cs.step;
        sp_component_t c = sp_component_t();
        c.inertia_kg_m2 = ii;
        c.stiffness_nm_rad = omega * omega * ired;
        c.damping_nms_rad = 2.0 * zeta * std::sqrt(c.stiffness_nm_rad * ired);
        c.friction_nms_rad =
            ii * (kind == light ? log_uniform(rng, 1e-3, 0.1) : log_uniform(rng, 0.1, 100.0));
        if (kind == dampers && u01(rng) < 0.5) {
            c.stiffness_nm_rad = 0.0;
        }
        if (kind == mixed) {
            const double r = u01(rng);
            if (r < 0.25) {
                c.stiffness_nm_rad = 0.0;
            } else if (r < 0.5) {
                c.damping_nms_rad = 0.0;
            } else if (r < 0.6 && i > 0) {
                c.stiffness_nm_rad = c.damping_nms_rad = 0.0;
            }
            if (u01(rng) < 0.3) {
                c.friction_nms_rad = 0.0;
            }
        }
        if (kind == frictionless || kind == undamped) {
            c.friction_nms_rad = 0.0;
        }
        if (kind == undamped) {
            c.damping_nms_rad = 0.0;
        }
        if (i == 0 && kind != grounded && kind != mixed && kind != undamped) {
            c.stiffness_nm_rad = c.damping_nms_rad = 0.0;
        }
        cs.k.push_back(c);
    }
    cs.name = std::string(kind_name(kind)) + " n=" + std::to_string(n) + " T=" + sci(cs.step);
    return cs;
}

// The same case with gears and, if `branch`, a random tree: every mass after the first
// gets a ratio of either sign between 0.2 and 5 (or none), and a parent drawn among
// the masses before it.
inline Case geared_case(std::mt19937_64 &rng, const Case &base, bool branch)
{
    Case cs = base;
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    const int n = static_cast<int>(cs.k.size());
    for (int i = 0; i < n; ++i) {
        sp_component_t &c = cs.k[static_cast<size_t>(i)];
        if (u01(rng) < 0.75) {
            c.gear_ratio = log_uniform(rng, 0.2, 5.0) * (u01(rng) < 0.5 ? -1.0 : 1.0);
        }
        if (branch && i > 1) {
            std::uniform_int_distribution<int> pick(1, i);
            c.parent = pick(rng);
        }
    }
    cs.name += branch ? " tree" : " geared";
    return cs;
}

inline sp_chain_t as_chain(const Case &cs)
{
    sp_chain_t ch;
    ch.components = cs.k.data();
    ch.n_masses = static_cast<int>(cs.k.size());
    ch.angles = 0;
    return ch;
}

}  // namespace sptest

#endif
