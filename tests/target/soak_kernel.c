/* One variant's side of the soak (soak.h): SK_RESET, SK_STEP and SK_CHAIN name its
 * functions. */
#include "plant_gen.h"
#include "soak.h"

#if PLANT_NU != SK_NU || PLANT_NY != SK_NY
#error "the soak expects the default two-mass plant"
#endif

static sp_real_t sk_x[PLANT_STATE_LEN];
static double sk_work[SP_WORK_LEN(PLANT_N_MASSES)];

double SK_RESET(void)
{
    sp_state_zero(&plant, sk_x);
    double excess = 0.0;
    if (sp_plant_check_poles(&plant, &excess, sk_work, SP_WORK_LEN(PLANT_N_MASSES)) != SP_OK) {
        return -1.0;
    }
    return -excess;
}

void SK_CHAIN(double *inertia, double *stiffness)
{
    static const sp_component_t chain[PLANT_N_MASSES] = PLANT_COMPONENTS;
    for (int i = 0; i < PLANT_N_MASSES; ++i) {
        inertia[i] = chain[i].inertia_kg_m2;
        stiffness[i] = chain[i].stiffness_nm_rad;
    }
}

void SK_STEP(const double *u, double *y)
{
    sp_real_t ur[PLANT_NU];
    sp_real_t yr[PLANT_NY];
    for (int i = 0; i < PLANT_NU; ++i) {
        ur[i] = (sp_real_t)u[i];
    }
    sp_step(&plant, sk_x, ur, yr);
    for (int i = 0; i < PLANT_NY; ++i) {
        y[i] = (double)yr[i];
    }
}
