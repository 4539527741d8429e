/* gaitsim/stream_sim.h: streaming a running simulation (gaitsim/sim.h, gaitsim/msk.h)
 * with one call per step; see gaitsim/stream.h for the publisher itself.
 *
 *     gs_stream_describe_sim(lcm, model, nreward, reward_names);  // once, after open
 *     ... every step:  gs_stream_publish_sim(lcm, env, episode, model, sim, msk, u);
 *
 * Both do nothing for a NULL stream; gs_stream_publish_sim gathers the state only when
 * one is due (gs_stream_state_due), so calling it every step costs a comparison. */
#ifndef GAITSIM_STREAM_SIM_H
#define GAITSIM_STREAM_SIM_H

#include "gaitsim/msk.h"
#include "gaitsim/sim.h"
#include "gaitsim/stream.h"

#ifdef __cplusplus
extern "C" {
#endif

/* "foot_r", "foot_l": the names of GS_FOOT_R and GS_FOOT_L in the description. */
extern const char *const gs_stream_foot_names[GS_FOOT_COUNT];

/* gs_stream_describe with the simulation's two feet. */
int gs_stream_describe_sim(gs_stream *lcm, const gs_model *m, int nreward, const char *const *reward_names);

/* Publishes environment env's state when due: coordinates and speeds (gs_sim_state), the
 * pose and origin velocity of body 0 (the pelvis), each foot's ground reaction force,
 * centre of pressure and contact flag (gs_sim_foot), and, when ms is not NULL, the
 * muscles' activations, fiber lengths, tendon forces and excitations u (nmuscle; NULL:
 * sent as zeros). Returns 1 when sent, 0 when not due, -1 on failure (counted). */
int gs_stream_publish_sim(gs_stream *lcm, int env, int episode, const gs_model *m, gs_sim *s,
                          gs_msk *ms, const double *u);

#ifdef __cplusplus
}
#endif

#endif
