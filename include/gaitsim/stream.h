/* gaitsim/stream.h: live streaming of a run over LCM (Lightweight Communications and
 * Marshalling, lcm-proj.github.io), for gaitsim-monitor, lcm-logger and lcm-spy.
 *
 * A run opens one publisher; every call below accepts a NULL stream and then does nothing,
 * so a tool keeps `gs_stream *lcm = NULL` when --lcm is absent and calls the publish
 * functions unconditionally. Wiring a tool (docs/lcm.md has the full example):
 *
 *     gs_stream_flags lf = GS_STREAM_FLAGS_INIT;        // --lcm [URL] --lcm-hz ... in argv
 *     ...  int r = gs_stream_parse_flag(&lf, argc, argv, &i, err, sizeof err);
 *     gs_stream *lcm = NULL;
 *     if (lf.enabled && !(lcm = gs_stream_open_flags(&lf, err, sizeof err)) && lf.required)
 *         { fprintf(stderr, "%s\n", err); return 1; }
 *     gs_stream_describe(lcm, model, 2, foot_names, nreward, reward_names);
 *     ...  if (gs_stream_state_due(lcm, env, t)) { gs_stream_sim_state st = {...};
 *                                                   gs_stream_publish_state(lcm, &st); }
 *     gs_stream_close(lcm);
 *
 * Channels are PREFIX/SIM_STATE, PREFIX/EVENT, PREFIX/TRAIN, PREFIX/EVAL, PREFIX/MODEL and
 * PREFIX/MODEL_REQUEST (one prefix per run, default "GAITSIM"); the message types are
 * lcm/<name>.lcm, generated into build/gen/gaitsim_<name>.h.
 *
 * Simulations use gaitsim/stream_sim.h: gs_stream_publish_sim(lcm, env, episode, m, sim,
 * msk, u) once per step.
 *
 * Publishing never blocks: with a network provider the caller's thread only encodes into
 * a 64-slot queue that a sender thread empties with lcm_publish (a full queue drops and
 * counts the message); model requests are polled with lcm_handle_timeout(0) (on udpm they
 * arrive on the port one above the stream's, gs_stream_request_url); a failed send is
 * counted (one warning on stderr) while the run goes on. One thread publishes: the
 * functions are not meant to be called from several threads at once. memq:// sends
 * inline, so a test sees a message as soon as the call returns. */
#ifndef GAITSIM_STREAM_H
#define GAITSIM_STREAM_H

#include <stddef.h>
#include <lcm/lcm.h>

#include "gaitsim/model.h"

#ifdef __cplusplus
extern "C" {
#endif

#define GS_STREAM_DEFAULT_PREFIX "GAITSIM"
#define GS_STREAM_PREFIX_MAX 64   /* bytes, terminating NUL included */
#define GS_STREAM_CHANNEL_MAX 96  /* PREFIX/SUFFIX, terminating NUL included */

/* Message kinds, one per channel suffix. GS_MSG_FOREIGN: not one of ours. */
typedef enum {
    GS_MSG_FOREIGN = 0,
    GS_MSG_SIM_STATE,     /* PREFIX/SIM_STATE     gaitsim_sim_state */
    GS_MSG_EVENT,         /* PREFIX/EVENT         gaitsim_episode_event */
    GS_MSG_TRAIN,         /* PREFIX/TRAIN         gaitsim_train_progress */
    GS_MSG_EVAL,          /* PREFIX/EVAL          gaitsim_eval_progress */
    GS_MSG_MODEL,         /* PREFIX/MODEL         gaitsim_model_description */
    GS_MSG_MODEL_REQUEST, /* PREFIX/MODEL_REQUEST gaitsim_model_request */
    GS_MSG_NKIND
} gs_msg_kind;

/* "SIM_STATE", "EVENT", ...; "FOREIGN" for GS_MSG_FOREIGN. */
const char *gs_msg_suffix(gs_msg_kind kind);

/* Writes PREFIX/SUFFIX into out (n bytes). Returns 0, or -1 when it does not fit. */
int gs_stream_channel(char *out, size_t n, const char *prefix, gs_msg_kind kind);

/* A prefix is 1..63 characters of [A-Za-z0-9_.-]. Returns 1 when valid. */
int gs_stream_prefix_valid(const char *prefix);

/* Where model requests go for a stream on `url` (NULL or "": LCM_DEFAULT_URL, else LCM's
 * default): for udpm://ADDRESS:PORT?opts the same group on PORT + 1, written into out, and
 * 1 is returned; 0 for other providers (memq://, file://, ...: requests travel on the
 * stream's own instance); -1 for a udpm URL that cannot be parsed. The publisher listens
 * there so that it does not receive its own state stream. */
int gs_stream_request_url(const char *url, char *out, size_t n);

/* ---- command-line flags shared by gaitsim-sim, gaitsim-train, gaitsim-eval ---- */
typedef struct {
    int enabled;          /* --lcm given */
    const char *url;      /* --lcm URL; NULL: LCM's default (honours LCM_DEFAULT_URL) */
    const char *prefix;   /* --lcm-prefix P (default GS_STREAM_DEFAULT_PREFIX) */
    double hz;            /* --lcm-hz RATE: sim_state messages per simulated second */
    int env;              /* --lcm-env N: the environment whose state is streamed */
    int required;         /* --lcm-required: stop when LCM cannot start */
} gs_stream_flags;

#define GS_STREAM_FLAGS_INIT { 0, NULL, GS_STREAM_DEFAULT_PREFIX, 50.0, 0, 0 }

/* Usage text for the flags above, one flag per line, indented by two spaces. */
extern const char gs_stream_flags_usage[];

/* Looks at argv[*i]. When it is one of the flags above, consumes it (and its value:
 * --lcm takes the next argument as URL only when it contains "://"), advances *i to the
 * last argument used and returns 1. Returns 0 when argv[*i] is not a stream flag, -1
 * with a message in err when its value is missing or invalid. */
int gs_stream_parse_flag(gs_stream_flags *f, int argc, char **argv, int *i, char *err, size_t errsz);

/* ---- the publisher ---- */
typedef struct gs_stream gs_stream;

typedef struct {
    long published[GS_MSG_NKIND]; /* messages sent, by kind */
    long failed;                  /* lcm_publish failures (counted, not retried) */
    long dropped;                 /* messages dropped because the send queue was full */
    long requests;                /* model requests answered */
    long skipped_states;          /* gs_stream_publish_state calls that were not due */
} gs_stream_counts;

/* Opens a publisher on `url` (NULL or "": LCM's default provider, which honours the
 * LCM_DEFAULT_URL environment variable) with channels under `prefix` (NULL: default) and
 * sim_state messages limited to state_hz per simulated second (<= 0: no limit).
 * Only environment 0 streams its state; gs_stream_set_env changes that.
 * On failure (bad URL, no network, bad prefix) err says why. When `required` is 0 the
 * message is also printed on stderr as a warning that the run goes on without streaming;
 * NULL is returned in both cases. */
gs_stream *gs_stream_open(const char *url, const char *prefix, double state_hz, int required,
                          char *err, size_t errsz);

/* gs_stream_open with the parsed flags (NULL when the flags do not enable streaming). */
gs_stream *gs_stream_open_flags(const gs_stream_flags *f, char *err, size_t errsz);

/* Prints a summary of failures, if any, on stderr and frees everything. NULL is fine. */
void gs_stream_close(gs_stream *s);

void gs_stream_set_env(gs_stream *s, int env);
/* Counts so far (a snapshot, valid until the next call); NULL when s is NULL. Messages
 * still queued for the sender thread are in none of the counts. */
const gs_stream_counts *gs_stream_get_counts(gs_stream *s);
lcm_t *gs_stream_lcm(gs_stream *s);         /* the underlying LCM instance (tests, tools) */
const char *gs_stream_prefix(const gs_stream *s);

/* Publishes the model description (coordinate, muscle and body names from m; foot and
 * reward component names as given, the feet also naming the contact flags, one per foot;
 * arrays may be NULL when the count is 0) and keeps it to answer every later
 * model_request. Returns 0, -1 on failure. */
int gs_stream_describe(gs_stream *s, const gs_model *m, int nfoot, const char *const *foot_names,
                       int nreward, const char *const *reward_names);

/* Answers pending model requests without blocking (lcm_handle_timeout(0)). The publish
 * functions below call it at most every 50 ms of wall time; a tool that publishes rarely
 * may call it itself. Returns the number of messages handled. */
int gs_stream_poll(gs_stream *s);

/* One environment's state, pointing at the caller's arrays (nothing is kept after the
 * call). A NULL array is sent as zeros. */
typedef struct {
    double time;                 /* simulated time (s) */
    int env, episode;
    int ncoord;
    const double *q;             /* ncoord: coordinates in model order (rad, m) */
    const double *qdot;          /* ncoord (rad/s, m/s) */
    double pelvis_pos[3];        /* pelvis origin in ground (m) */
    double pelvis_quat[4];       /* pelvis orientation in ground, w x y z */
    double pelvis_vel[3];        /* pelvis origin velocity in ground (m/s) */
    int nmuscle;
    const double *excitation;    /* nmuscle (0..1) */
    const double *activation;    /* nmuscle (0..1) */
    const double *fiber_length;  /* nmuscle (m) */
    const double *tendon_force;  /* nmuscle (N) */
    int nfoot;
    const double *grf;           /* nfoot x 3, row-major: force on each foot in ground (N) */
    const double *cop;           /* nfoot x 3: centre of pressure in ground (m) */
    int ncontact;
    const unsigned char *contact;/* ncontact: 1 when contact element k (foot k for gaitsim's
                                    tools) touches the ground */
} gs_stream_sim_state;

/* 1 when a state of environment `env` at simulated time t would be published now: env is
 * the streamed one and t reached the next multiple of 1/state_hz after the last published
 * state (or time went back, i.e. a new episode). 0 otherwise and for a NULL stream. Lets
 * the caller skip gathering a state that would not be sent. */
int gs_stream_state_due(const gs_stream *s, int env, double t);

/* Publishes st when gs_stream_state_due says so. Returns 1 when sent, 0 when not due,
 * -1 when publishing failed (counted; the run goes on). */
int gs_stream_publish_state(gs_stream *s, const gs_stream_sim_state *st);

/* Episode and trial events (kind: GAITSIM_EPISODE_EVENT_START, _FALL, _END from the
 * generated header, or the values 1, 2, 3). Strings may be NULL (sent empty). */
typedef struct {
    int kind;               /* 1 start, 2 fall, 3 end */
    int env, episode;
    double time;            /* simulated time within the episode (s) */
    const char *cause;      /* fall: what ended the episode */
    int survived;           /* end: 1 when the episode ran its full length */
    const char *controller; /* evaluation trials */
    const char *condition;  /* evaluation trials */
} gs_stream_event_info;

int gs_stream_event(gs_stream *s, const gs_stream_event_info *e);
int gs_stream_episode_start(gs_stream *s, int env, int episode);
int gs_stream_episode_fall(gs_stream *s, int env, int episode, double t, const char *cause);
int gs_stream_episode_end(gs_stream *s, int env, int episode, double t, int survived);

/* One training update. */
typedef struct {
    int update;
    long long samples;                /* environment steps so far */
    double samples_per_second;
    double wall_time;                 /* s since training started */
    int nreward;
    const char *const *reward_names;  /* nreward */
    const double *rewards;            /* nreward: mean per step over the update */
    int nloss;
    const char *const *loss_names;    /* nloss */
    const double *losses;             /* nloss */
    double kl, entropy;
    double mean_episode_length;       /* steps; 0 when no episode finished */
} gs_stream_train_info;

int gs_stream_train(gs_stream *s, const gs_stream_train_info *p);

/* The evaluation's survival table so far. */
typedef struct {
    int trials_done, trials_total;
    int ncontroller;
    const char *const *controllers; /* ncontroller */
    int ncondition;
    const char *const *conditions;  /* ncondition */
    const int *done;                /* ncontroller x ncondition, row-major: trials finished */
    const int *survived;            /* ncontroller x ncondition: of which survived */
} gs_stream_eval_info;

int gs_stream_eval(gs_stream *s, const gs_stream_eval_info *p);

#ifdef __cplusplus
}
#endif

#endif
