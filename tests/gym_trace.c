/* gym_trace.c: the C side of tests/test_python.sh. Runs the gait task (task_gait.h) as
 * gaitsim-train and gaitsim-eval drive it, without gym.h, and writes what it saw, so that
 * the Python package's episodes can be compared with it bit for bit:
 *
 *   gym_trace actions MODEL REFERENCE EPISODE_S SEED REFERENCE_OBS ACTIONS.bin OUT.bin
 *       reset(SEED), then one step per action row of ACTIONS.bin (float32, action_size
 *       each) until the rows or the episode end (REFERENCE_OBS: the task key, 0 or 1);
 *   gym_trace policy MODEL REFERENCE CHECKPOINT EPISODE_S SEED OUT.bin
 *       reset(SEED), then the checkpoint's deterministic action (gaitsim-eval's: the
 *       policy mean made the expected clipped excitation) until the episode ends.
 *
 * OUT.bin: int32 obs_size, int32 action_size, the first observation (float32 x obs_size),
 * then per step the observation, float32 reward, int32 status (gs_step_status) and int32
 * fall cause (gs_gait_fall after a termination, as gaitsim-eval reads it).
 * Exit status 0, or 1 with a message. */
#include "gaitsim/checkpoint.h"
#include "gaitsim/task_gait.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int die(const char *what)
{
    fprintf(stderr, "gym_trace: %s\n", what);
    return 1;
}

static int write_step(FILE *f, const float *obs, int n, float reward, int32_t status, int32_t fall)
{
    return fwrite(obs, sizeof *obs, (size_t)n, f) != (size_t)n || fwrite(&reward, sizeof reward, 1, f) != 1 ||
           fwrite(&status, sizeof status, 1, f) != 1 || fwrite(&fall, sizeof fall, 1, f) != 1;
}

int main(int argc, char **argv)
{
    int policy_mode = argc == 8 && !strcmp(argv[1], "policy");
    if (!policy_mode && !(argc == 9 && !strcmp(argv[1], "actions")))
        return die("usage: gym_trace actions MODEL REFERENCE EPISODE_S SEED REFERENCE_OBS ACTIONS.bin OUT.bin\n"
                   "       gym_trace policy MODEL REFERENCE CHECKPOINT EPISODE_S SEED OUT.bin");
    const char *ckpt = policy_mode ? argv[4] : NULL, *actions_path = policy_mode ? NULL : argv[7];
    double episode_s = atof(argv[policy_mode ? 5 : 4]);
    uint64_t seed = strtoull(argv[policy_mode ? 6 : 5], NULL, 10);
    char err[1024];
    gs_model *m = gs_model_load(argv[2], NULL, err, sizeof err);
    gs_reference *ref = m ? gs_reference_load(argv[3], m, err, sizeof err) : NULL;
    if (!ref) return die(err);
    gs_policy_checkpoint pol;
    if (ckpt && gs_checkpoint_load_policy(ckpt, "gait", 0, gs_gait_action_size(m), &pol, err, sizeof err))
        return die(err);
    gs_gait_config cfg;
    gs_gait_config_default(&cfg);
    cfg.episode_s = episode_s;
    cfg.reference_obs = ckpt ? pol.obs_size == gs_gait_obs_size(m) + gs_gait_reference_obs_size(m) : atoi(argv[6]);
    gs_env *env = gs_env_gait_create(m, ref, &cfg, err, sizeof err);
    if (!env) return die(err);
    int D = env->obs_size, A = env->action_size;
    float *obs = malloc(sizeof(float) * (size_t)D), *act = malloc(sizeof(float) * (size_t)A);
    float *scratch = malloc(sizeof(float) * (size_t)D);
    gs_mlp_cache cache;
    memset(&cache, 0, sizeof cache);
    if (!obs || !act || !scratch || (ckpt && gs_mlp_cache_create(&cache, &pol.arch, 1))) return die("out of memory");
    FILE *in = actions_path ? fopen(actions_path, "rb") : NULL;
    FILE *out = fopen(argv[argc - 1], "wb");
    if ((actions_path && !in) || !out) return die("cannot open the actions or the output file");
    int32_t sizes[2] = {D, A};
    env->reset(env, seed, obs);
    int bad = fwrite(sizes, sizeof sizes, 1, out) != 1 || fwrite(obs, sizeof *obs, (size_t)D, out) != (size_t)D;
    for (gs_step_status st = GS_STEP_CONTINUE; st == GS_STEP_CONTINUE && !bad;) {
        if (ckpt) {
            gs_policy_checkpoint_act(&pol, &cache, obs, 1, scratch, act);
            gs_gait_expected_action(m, pol.log_std, act);
        } else if (fread(act, sizeof *act, (size_t)A, in) != (size_t)A) {
            break;
        }
        float reward;
        st = env->step(env, act, obs, &reward);
        gs_fall_cause fall = st == GS_STEP_TERMINATED ? gs_gait_fall(gs_gait_msk(env), cfg.fall_height) : GS_FALL_NONE;
        bad = write_step(out, obs, D, reward, (int32_t)st, (int32_t)fall);
    }
    if (fclose(out) || bad) return die("cannot write the output file");
    if (in) fclose(in);
    if (ckpt) {
        gs_mlp_cache_free(&cache);
        gs_policy_checkpoint_free(&pol);
    }
    free(obs);
    free(act);
    free(scratch);
    env->free(env);
    gs_reference_free(ref);
    gs_model_free(m);
    return 0;
}
