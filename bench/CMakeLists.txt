# Benchmarks (host only; not tests). lib: the kernel and discretisation benchmark that
# scripts/bench runs with openTorsion as the baseline.
add_subdirectory(lib)
# emu: sixpole-emu against bare clock_nanosleep and C-echo baselines (under scripts/vcan-run).
add_subdirectory(emu)
