/* nn_variant.h (private): one instruction-set variant of the NN kernels in a portable
 * build (Makefile, PORTABLE=1). nn_gemm.c and nn_act.c are compiled twice, for the
 * baseline and with -mavx2 -mfma, with this file forced in (-include) and GS_NN_VARIANT
 * set to baseline or avx2: their external functions become nn_<variant>_<name>, and
 * nn_dispatch.c defines the public names, each calling the variant chosen at start. */
#ifndef GAITSIM_NN_VARIANT_H
#define GAITSIM_NN_VARIANT_H

#define NN_VARIANT_NAME2(v, f) nn_##v##_##f
#define NN_VARIANT_NAME(v, f) NN_VARIANT_NAME2(v, f)

#define gs_gemm NN_VARIANT_NAME(GS_NN_VARIANT, gs_gemm)
#define gs_gemm_ex NN_VARIANT_NAME(GS_NN_VARIANT, gs_gemm_ex)
#define gs_gemm_pool NN_VARIANT_NAME(GS_NN_VARIANT, gs_gemm_pool)
#define gs_gemm_packed_size NN_VARIANT_NAME(GS_NN_VARIANT, gs_gemm_packed_size)
#define gs_gemm_pack_b NN_VARIANT_NAME(GS_NN_VARIANT, gs_gemm_pack_b)
#define gs_activation_name NN_VARIANT_NAME(GS_NN_VARIANT, gs_activation_name)
#define gs_activation_parse NN_VARIANT_NAME(GS_NN_VARIANT, gs_activation_parse)
#define gs_activation_forward NN_VARIANT_NAME(GS_NN_VARIANT, gs_activation_forward)
#define gs_activation_backward NN_VARIANT_NAME(GS_NN_VARIANT, gs_activation_backward)

#endif
