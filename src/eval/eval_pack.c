/* eval_pack.c: a trial's measures as bytes (gaitsim/eval.h), so that the ranks of a job
 * can send theirs to rank 0 (docs/cluster.md). The struct itself, then its arrays: the
 * joint indices (njoint), the RMS differences (njoint), the activation cycles
 * (nmuscle x GS_CYCLE_POINTS) and the joint cycles (njoint x GS_CYCLE_POINTS). */
#include "gaitsim/eval.h"

#include <stdlib.h>
#include <string.h>

static size_t joint_bytes(const gs_trial_result *r) { return (size_t)r->njoint * sizeof *r->joint; }
static size_t rms_bytes(const gs_trial_result *r) { return (size_t)r->njoint * sizeof *r->rms_deg; }
static size_t act_bytes(const gs_trial_result *r) { return (size_t)r->nmuscle * GS_CYCLE_POINTS * sizeof *r->act_cycle; }
static size_t q_bytes(const gs_trial_result *r) { return (size_t)r->njoint * GS_CYCLE_POINTS * sizeof *r->q_cycle; }

size_t gs_trial_result_packed_size(const gs_trial_result *r)
{
    return sizeof *r + joint_bytes(r) + rms_bytes(r) + act_bytes(r) + q_bytes(r);
}

void gs_trial_result_pack(const gs_trial_result *r, unsigned char *buf)
{
    memcpy(buf, r, sizeof *r);
    buf += sizeof *r;
    const void *arrays[4] = {r->joint, r->rms_deg, r->act_cycle, r->q_cycle};
    size_t sizes[4] = {joint_bytes(r), rms_bytes(r), act_bytes(r), q_bytes(r)};
    for (int k = 0; k < 4; k++) {
        if (sizes[k]) memcpy(buf, arrays[k], sizes[k]);
        buf += sizes[k];
    }
}

/* The arrays are allocated as gs_eval_trial allocates them (one element more, so that an
 * empty one is not NULL). */
size_t gs_trial_result_unpack(gs_trial_result *r, const unsigned char *buf, size_t n)
{
    memset(r, 0, sizeof *r);
    if (n < sizeof *r) return 0;
    gs_trial_result head;
    memcpy(&head, buf, sizeof head);
    if (head.njoint < 0 || head.nmuscle < 0 || head.njoint > 100000 || head.nmuscle > 100000) return 0;
    size_t total = gs_trial_result_packed_size(&head);
    if (n < total) return 0;
    *r = head;
    r->coords = r->states = NULL;
    r->joint = malloc(joint_bytes(&head) + sizeof *r->joint);
    r->rms_deg = malloc(rms_bytes(&head) + sizeof *r->rms_deg);
    r->act_cycle = malloc(act_bytes(&head) + sizeof *r->act_cycle);
    r->q_cycle = malloc(q_bytes(&head) + sizeof *r->q_cycle);
    if (!r->joint || !r->rms_deg || !r->act_cycle || !r->q_cycle) {
        gs_trial_result_free(r);
        return 0;
    }
    buf += sizeof head;
    void *arrays[4] = {r->joint, r->rms_deg, r->act_cycle, r->q_cycle};
    size_t sizes[4] = {joint_bytes(&head), rms_bytes(&head), act_bytes(&head), q_bytes(&head)};
    for (int k = 0; k < 4; k++) {
        if (sizes[k]) memcpy(arrays[k], buf, sizes[k]);
        buf += sizes[k];
    }
    return total;
}
