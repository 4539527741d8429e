/* gaitsim/stream_msg.h: the receiving side of gaitsim's LCM stream (gaitsim/stream.h):
 * checked decoding of received messages, LCM logs (the format lcm-logger writes and
 * lcm-logplayer plays) and the replay of a logged state stream into an OpenSim .mot.
 *
 * Nothing here trusts the bytes it is given. LCM's generated decoders read array counts
 * from the message and allocate before checking them against the message length, and
 * leave strings unterminated when told to; gs_msg_decode first walks the wire layout of
 * the channel's type, checking every count, length and string terminator against the
 * bytes there are, and decodes only what passes. */
#ifndef GAITSIM_STREAM_MSG_H
#define GAITSIM_STREAM_MSG_H

#include <stddef.h>
#include <stdint.h>

#include "gaitsim/stream.h"
#include "gaitsim_sim_state.h"
#include "gaitsim_episode_event.h"
#include "gaitsim_train_progress.h"
#include "gaitsim_eval_progress.h"
#include "gaitsim_model_description.h"
#include "gaitsim_model_request.h"

#ifdef __cplusplus
extern "C" {
#endif

/* One decoded message; which member is valid says `kind`. */
typedef struct {
    gs_msg_kind kind; /* GS_MSG_FOREIGN: nothing decoded */
    union {
        gaitsim_sim_state sim_state;
        gaitsim_episode_event event;
        gaitsim_train_progress train;
        gaitsim_eval_progress eval;
        gaitsim_model_description model;
        gaitsim_model_request request;
    } u;
} gs_msg;

/* What a receiver has seen. */
typedef struct {
    long count[GS_MSG_NKIND]; /* decoded, by kind; count[GS_MSG_FOREIGN]: other channels */
    long malformed;           /* on one of our channels but not a valid message of its type
                                 (truncated, wrong fingerprint, bad counts, random bytes) */
} gs_msg_counts;

/* The kind of a channel under prefix (PREFIX/SUFFIX), GS_MSG_FOREIGN for any other. */
gs_msg_kind gs_msg_channel_kind(const char *prefix, const char *channel);

/* Decodes `len` bytes received on `channel`. Returns the kind (> 0) with *out holding the
 * message (release it with gs_msg_free), GS_MSG_FOREIGN (0) for a channel that is not
 * ours, or -1 for a malformed message. Counts the outcome in *counts when not NULL.
 * out->kind is always set, so gs_msg_free(out) is safe after any return. */
int gs_msg_decode(const char *prefix, const char *channel, const void *data, int len,
                  gs_msg *out, gs_msg_counts *counts);
void gs_msg_free(gs_msg *m);

/* 1 when data[0..len) has exactly the wire layout of `kind` (after the 8-byte
 * fingerprint, which is checked too). */
int gs_msg_valid(gs_msg_kind kind, const void *data, int len);

/* ---- recording ---- */
typedef struct gs_log gs_log;

/* Starts an LCM event log at path: it is written as path.partial and renamed to path by a
 * successful gs_log_close, so path only ever holds a complete log. NULL with a message in
 * err on failure. */
gs_log *gs_log_open(const char *path, char *err, size_t errsz);

/* Appends one event (utime: receive time, microseconds since the Unix epoch). Returns 0,
 * -1 on a write error (reported by gs_log_close). */
int gs_log_write(gs_log *l, int64_t utime, const char *channel, const void *data, int len);

long gs_log_events(const gs_log *l);

/* Flushes, fsyncs, closes and renames into place. Returns 0, or -1 with err naming the
 * file. Frees l in every case. */
int gs_log_close(gs_log *l, char *err, size_t errsz);

/* ---- replay into a motion file ---- */
typedef struct {
    const char *prefix; /* NULL: the prefix of the first .../SIM_STATE channel in the log */
    int env;            /* environment to replay; -1: the first one in the log */
    int episode;        /* episode of that environment; -1: the first one in the log */
} gs_replay_options;

typedef struct {
    char prefix[GS_STREAM_PREFIX_MAX]; /* the prefix replayed */
    int env, episode;                  /* the environment and episode replayed */
    int rows;                          /* states written */
    int ncoord;                        /* coordinate columns */
    long events;                       /* events read from the log */
    long malformed;                    /* events on the prefix that did not decode */
    long other;                        /* states of other envs, episodes or shapes */
    long nonfinite;                    /* states of the episode with a NaN or infinite coordinate (skipped) */
    long corrupt;                      /* stretches of the file that are not events (skipped) */
    long truncated;                    /* 1 when the last event is cut short by the end of the file */
} gs_replay_result;

/* What gs_log_check found: well-formed events (sync word, lengths inside the file), corrupt
 * stretches between them and a cut-short last event. */
typedef struct {
    long events, corrupt, truncated;
} gs_log_check_result;

/* Scans an LCM log (lcm-logger's format) without trusting its lengths. 0, or -1 with a
 * message when it cannot be read. liblcm's own reader (file:// URLs, lcm-logplayer) must
 * only be given a log with no corrupt stretch and no truncated event. */
int gs_log_check(const char *path, gs_log_check_result *res, char *err, size_t errsz);

/* Reads the LCM log at log_path and writes the coordinates of one environment's episode as
 * an OpenSim motion file (version=1, inDegrees=yes: rotational coordinates in degrees,
 * translational in metres), columns named by the logged model_description. Rows keep the
 * log's order; a state whose time does not increase is skipped (counted in other). The
 * file is written atomically. Returns 0, or -1 with a message in err (no description in
 * the log, no states, unreadable log, unwritable file). res may be NULL. */
int gs_replay_to_mot(const char *log_path, const char *mot_path, const gs_replay_options *opt,
                     gs_replay_result *res, char *err, size_t errsz);

#ifdef __cplusplus
}
#endif

#endif
