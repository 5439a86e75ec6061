/* The banded step for x86-64-v4 (AVX-512: eight doubles a vector; gcc's tiles of sixteen
 * masses): band_kernel.h compiled with -march=x86-64-v4 -mprefer-vector-width=512
 * (lib/CMakeLists.txt, SIXPOLE_DISPATCH); sp_band_step calls it for the plants whose level
 * sp_plant_init chose from the CPU. */
#include "internal.h"

#if SP_HAS_BAND && SP_BAND_DISPATCH
#define BAND_KERNEL_STEP sp_band_step_v4
#define BAND_KERNEL_LANES sp_band_lanes_v4
#include "band_kernel.h"
#else
/* Nothing to build (ISO C wants a declaration in every unit). */
typedef int sp_band_v4_absent;
#endif
