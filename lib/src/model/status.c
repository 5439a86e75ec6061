#include "sixpole/sixpole.h"

const char *sp_status_str(int status)
{
    switch (status) {
    case SP_OK: return "ok";
    case SP_WARN_POLES: return "rounding moved a pole of the plant onto or outside the unit circle";
    case SP_WARN_UNSTABLE: return "the component-wise scheme is unstable at this step";
    case SP_ERR_ARGUMENT: return "invalid argument";
    case SP_ERR_COUNT: return "number of masses out of range";
    case SP_ERR_STORAGE: return "buffer too short for this chain";
    case SP_ERR_PARAMETER: return "invalid component parameter";
    case SP_ERR_STEP: return "step must be positive and finite";
    case SP_ERR_NUMERIC: return "discretisation failed numerically";
    default: return "unknown status";
    }
}

const char *sp_param_name(sp_param_t param)
{
    switch (param) {
    case sp_param_none: return "none";
    case sp_param_inertia: return "inertia";
    case sp_param_stiffness: return "stiffness";
    case sp_param_damping: return "damping";
    case sp_param_friction: return "friction";
    case sp_param_step: return "step";
    case sp_param_count: return "number of masses";
    case sp_param_gear: return "gear";
    case sp_param_parent: return "parent";
    case sp_param_lag: return "lag time constant";
    case sp_param_backlash: return "backlash";
    case sp_param_coulomb: return "coulomb";
    case sp_param_stiction: return "stiction";
    case sp_param_isa: return "instruction-set level";
    default: return "unknown parameter";
    }
}
