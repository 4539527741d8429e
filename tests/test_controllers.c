/* test_controllers.c: the shipped controllers (data/controllers/planar18_*.ckpt, the seven
 * of the paper's experiment) still walk with today's dynamics: each survives 10 s on flat
 * ground (mu 0.8) from two seeded starts, as gaitsim-eval runs them, and tracks the
 * reference on the way. A change to the step size, contact or muscle integration that
 * breaks a controller must retrain or fine-tune it in the same change (docs/training.md). */
#include "gaitsim/eval.h"
#include "gs_test.h"

#include <stdlib.h>
#include <string.h>

static const char *const CONTROLLERS[] = {"standard", "ACT", "STIF0", "STIF1", "STIF2", "STIF3", "ACT-random"};
#define NCONTROLLERS (int)(sizeof CONTROLLERS / sizeof CONTROLLERS[0])

/* Lower bound of the mean r_track over a 10 s walk: below what the shipped controllers
 * reach (0.94-0.97 over 20 s, docs/results.md) and above a walk that stays up but slips
 * off the reference's phase (0.85 over 10 s for the first controller shipped, whose phase
 * drifted 0.05 s per second; docs/task.md, "Long walks"). */
#define MIN_R_TRACK 0.9

TEST(shipped_controllers_walk_10_s_on_flat_ground)
{
    char err[1024];
    gs_model *m = gs_model_load("models/planar18.osim", NULL, err, sizeof err);
    gs_reference *ref = m ? gs_reference_load("data/walk_planar18.mot", m, err, sizeof err) : NULL;
    if (!ref) {
        CHECK(0, "%s", err);
        gs_model_free(m);
        return;
    }
    for (int c = 0; c < NCONTROLLERS; c++) {
        char path[256];
        snprintf(path, sizeof path, "data/controllers/planar18_%s.ckpt", CONTROLLERS[c]);
        gs_policy_checkpoint pol;
        if (gs_checkpoint_load_policy(path, "gait", 0, gs_gait_action_size(m), &pol, err, sizeof err)) {
            CHECK(0, "%s", err);
            continue;
        }
        for (int k = 0; k < 2; k++) {
            gs_trial_spec spec = {.model = m, .ref = ref, .policy = &pol, .scenario = GS_SCENARIO_FLAT,
                                  .condition = GS_EVAL_RUN_IN_MU, .duration = 10.0,
                                  .seed = gs_eval_trial_seed(1, 0, k), .stiffness_every = 10};
            gs_trial_result r;
            int rc = gs_eval_trial(&spec, &r, err, sizeof err);
            CHECK(rc == 0, "%s: %s", CONTROLLERS[c], err);
            if (rc == 0) {
                printf("  %-10s start %d (t_ref %.3f s): %s, r_track %.3f, %.2f m/s\n", CONTROLLERS[c], k, r.t_ref0,
                       r.survived ? "walked 10 s" : gs_fall_cause_name(r.cause), r.r_track_mean, r.speed);
                CHECK(r.survived, "%s fell after %.2f s (%s) from start %d", CONTROLLERS[c], r.fall_time,
                      gs_fall_cause_name(r.cause), k);
                CHECK(r.r_track_mean > MIN_R_TRACK, "%s: r_track %.3f", CONTROLLERS[c], r.r_track_mean);
            }
            gs_trial_result_free(&r);
        }
        gs_policy_checkpoint_free(&pol);
    }
    gs_reference_free(ref);
    gs_model_free(m);
}

int main(void)
{
    RUN(shipped_controllers_walk_10_s_on_flat_ground);
    return TEST_SUMMARY();
}
