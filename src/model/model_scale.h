/* model_scale.h: the uniform scaling of a loaded model (model_scale.c), called by the
 * loader (osim_load.c) for gs_load_options' height and mass. Not a public header. */
#ifndef GS_SRC_MODEL_SCALE_H
#define GS_SRC_MODEL_SCALE_H

#include "gaitsim/model.h"

/* Lengths of m by length_scale, masses by mass_scale, inertias by both (see model_scale.c). */
void gsi_model_scale(gs_model *m, double length_scale, double mass_scale);

#endif
