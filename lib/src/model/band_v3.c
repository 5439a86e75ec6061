/* The banded step for x86-64-v3 (AVX2 and FMA: four doubles a vector, fused
 * multiply-adds): band_kernel.h compiled with -march=x86-64-v3 (lib/CMakeLists.txt,
 * SIXPOLE_DISPATCH); sp_band_step calls it for the plants whose level sp_plant_init chose
 * from the CPU. */
#include "internal.h"

#if SP_HAS_BAND && SP_BAND_DISPATCH
#define BAND_KERNEL_STEP sp_band_step_v3
#define BAND_KERNEL_LANES sp_band_lanes_v3
#include "band_kernel.h"
#else
/* Nothing to build (ISO C wants a declaration in every unit). */
typedef int sp_band_v3_absent;
#endif
