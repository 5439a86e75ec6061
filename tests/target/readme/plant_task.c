#include "plant_task.h" /* includes plant_gen.h: sixpole-gen plant.yaml > plant_gen.h */

static sp_real_t x[PLANT_STATE_LEN]; /* the plant's state: all a firmware keeps */
static const sp_plant_t *active = &plant; /* the generated, constant plant */

void plant_start(void)
{
    sp_state_zero(&plant, x);
}

/* Every PLANT_STEP_NS (timer interrupt or paced loop): inputs u = [tau_1..tau_n, w_0],
 * outputs y = [w_1..w_n, M_1..M_n, Mc_1..Mc_n] at the start of the step. */
void plant_step(const sp_real_t u[PLANT_NU], sp_real_t y[PLANT_NY])
{
    sp_step(active, x, u, y);
}

/* Only to change parameters at start-up: discretise on the target instead. */
static sp_real_t coeff[SP_COEFF_LEN(PLANT_N_MASSES)];
static double work[SP_WORK_LEN(PLANT_N_MASSES)]; /* used during the call only */
static sp_plant_t retuned;

int plant_retune(double load_inertia_kg_m2)
{
    sp_component_t c[PLANT_N_MASSES] = PLANT_COMPONENTS;
    c[PLANT_N_MASSES - 1].inertia_kg_m2 = load_inertia_kg_m2;
    const sp_chain_t chain = {c, PLANT_N_MASSES, 0};
    /* SP_OK, SP_WARN_POLES (float rounding made a mode grow) or a negative error. */
    const int status = sp_plant_init(&retuned, &chain, PLANT_STEP_S, sp_method_zoh, coeff,
                                     SP_COEFF_LEN(PLANT_N_MASSES), work,
                                     SP_WORK_LEN(PLANT_N_MASSES), NULL);
    if (status >= 0) {
        active = &retuned; /* same chain structure, so the state carries over */
    }
    return status;
}
