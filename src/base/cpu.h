/* cpu.h (private): the instruction sets of the running CPU, for the kernels a portable
 * build (Makefile, PORTABLE=1) carries twice: the baseline x86-64-v2 code and an AVX2+FMA
 * one (nn_dispatch.c, muscle_thelen.c). GAITSIM_SIMD=baseline in the environment keeps
 * the baseline whatever the CPU (to test or time it). */
#ifndef GAITSIM_CPU_H
#define GAITSIM_CPU_H

#include <stdlib.h>
#include <string.h>

/* 1 when the AVX2+FMA code may run here. */
static inline int cpu_avx2_fma(void)
{
    const char *force = getenv("GAITSIM_SIMD");
    if (force && strcmp(force, "baseline") == 0) return 0;
#if defined(__x86_64__) || defined(__i386__)
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
    return 0;
#endif
}

#endif
