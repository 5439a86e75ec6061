/* The dense step of short chains for x86-64-v4 (AVX-512: eight doubles or sixteen floats a vector): dense_kernel.h compiled with
 * -march=x86-64-v4 (lib/CMakeLists.txt, SIXPOLE_DISPATCH); sp_step calls it for the
 * plants whose level sp_plant_init chose from the CPU. */
#include "internal.h"

#if SP_DENSE_DISPATCH
#define DENSE_KERNEL_STEP sp_dense_step_v4
#include "dense_kernel.h"
#else
/* Nothing to build (ISO C wants a declaration in every unit). */
typedef int sp_dense_v4_absent;
#endif
