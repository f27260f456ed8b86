/*
 * sftc_fp.h: no contraction of a * b + c to a fused multiply-add, whatever flags the build passes. Each
 * native FMU's source includes it before any function: the outputs are bit-identical to the Python FMUs'
 * only without contraction, and another tool's build of sources/ may not pass -ffp-contract=off (GCC
 * contracts by default outside ISO C mode, e.g. CMake's -std=gnu99, clang with -ffp-contract=on, the
 * default of Apple's clang), which changes the last bits on targets with FMA instructions (aarch64).
 */
#ifndef SFTC_FP_H
#define SFTC_FP_H
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#elif defined(_MSC_VER)
#pragma fp_contract(off)
#endif
#endif /* SFTC_FP_H */
