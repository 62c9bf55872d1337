/* DT_VECTOR_CLONES: the integrator's hot loops (over 13 or 26 doubles) built twice, one version
 * chosen once at load for the CPU (GCC's target_clones, an ifunc): AVX2, 4 doubles a vector,
 * where the CPU has it (lin_comb, the costliest loop of a run, halves), else the baseline
 * x86-64 SSE2 build. Neither version fuses a multiply and an add (AVX2 is not FMA) nor
 * reorders a sum (no -ffast-math), so both give the same bits: a run's output does not depend
 * on the machine. Empty elsewhere (other compilers, targets, or -DDT_NO_VECTOR_CLONES), and
 * under ThreadSanitizer, whose runtime is not up yet when the dynamic loader runs an ifunc's
 * resolver (every binary crashed at load). */
#ifndef DT_VECTOR_H
#define DT_VECTOR_H
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__) &&       \
    !defined(DT_NO_VECTOR_CLONES) && !defined(__SANITIZE_THREAD__)
#define DT_VECTOR_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define DT_VECTOR_CLONES
#endif
#endif
