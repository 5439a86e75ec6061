#ifndef PLANT_TASK_H
#define PLANT_TASK_H

#include "plant_gen.h"

void plant_start(void);
void plant_step(const sp_real_t u[PLANT_NU], sp_real_t y[PLANT_NY]);
int plant_retune(double load_inertia_kg_m2);

#endif
