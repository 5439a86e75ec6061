/// The independent reference for the component tests: the component's physical
/// state-space realisation (states: speed w_i and shaft twist theta_i; inputs w_{i-1},
/// M_{i,i+1}, M_i; outputs w_i, M_{i-1,i}, M_ic), with its responses from one matrix
/// exponential of the augmented matrix [[A, B], [0, 0]] t by Taylor series with scaling
/// and squaring, in double-double arithmetic (about 32 digits, portable C99).
/// It shares nothing with the library's closed forms: no roots and no regimes.
/// Squaring amplifies rounding by about |A t|, up to 1e10 on the stiff cases tested,
/// which double-double absorbs.
#ifndef SIXPOLE_TEST_COMPONENT_REFERENCE_H
#define SIXPOLE_TEST_COMPONENT_REFERENCE_H

#include "sixpole/sixpole.h"

/// Step responses (kind 0, including the direct term b of element (2,1)) or impulse
/// responses (kind 1, without it) at time t >= 0, row-major in f[9].
void reference_transient(const sp_component_t *c, int kind, double t, double f[9]);

#endif
