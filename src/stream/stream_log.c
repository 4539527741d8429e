/* stream_log.c: LCM event logs of a stream, and their replay into an OpenSim .mot
 * (gaitsim/stream_msg.h). Logs are written by liblcm's lcm_eventlog API, the same code
 * lcm-logger uses, so lcm-logplayer and lcm-spy read them. */
#include "gaitsim/stream_msg.h"
#include "gaitsim/storage.h"

#include <errno.h>
#include <lcm/eventlog.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "base/error.h"

struct gs_log {
    lcm_eventlog_t *log;
    char *path;     /* final name */
    char *partial;  /* path.partial, renamed to path on close */
    long events;    /* events written */
    int failed;     /* a write failed */
};

static char *join(const char *a, const char *b)
{
    size_t na = strlen(a), nb = strlen(b);
    char *s = malloc(na + nb + 1);
    if (s) { memcpy(s, a, na); memcpy(s + na, b, nb + 1); }
    return s;
}

gs_log *gs_log_open(const char *path, char *err, size_t errsz)
{
    gs_log *l = calloc(1, sizeof *l);
    if (!l || !(l->path = join(path, "")) || !(l->partial = join(path, ".partial"))) {
        gsi_set_err(err, errsz, "%s: out of memory", path);
        goto fail;
    }
    errno = 0;
    l->log = lcm_eventlog_create(l->partial, "w");
    if (!l->log) {
        gsi_set_err(err, errsz, "%s: cannot create the log (%s)", l->partial, errno ? strerror(errno) : "error");
        goto fail;
    }
    return l;
fail:
    if (l) { free(l->path); free(l->partial); free(l); }
    return NULL;
}

int gs_log_write(gs_log *l, int64_t utime, const char *channel, const void *data, int len)
{
    lcm_eventlog_event_t ev = {
        .eventnum = l->events, .timestamp = utime, .channellen = (int32_t)strlen(channel),
        .datalen = len, .channel = (char *)channel, .data = (void *)data,
    };
    if (lcm_eventlog_write_event(l->log, &ev) != 0) { l->failed = 1; return -1; }
    l->events++;
    return 0;
}

long gs_log_events(const gs_log *l) { return l ? l->events : 0; }

int gs_log_close(gs_log *l, char *err, size_t errsz)
{
    if (!l) return 0;
    int rc = 0;
    if (l->failed) { gsi_set_err(err, errsz, "%s: writing the log failed", l->partial); rc = -1; }
    if (rc == 0 && (fflush(l->log->f) != 0 || fsync(fileno(l->log->f)) != 0)) {
        gsi_set_err(err, errsz, "%s: cannot flush the log (%s)", l->partial, strerror(errno));
        rc = -1;
    }
    lcm_eventlog_destroy(l->log);
    if (rc == 0 && rename(l->partial, l->path) != 0) {
        gsi_set_err(err, errsz, "%s: cannot rename to %s (%s)", l->partial, l->path, strerror(errno));
        rc = -1;
    }
    free(l->path);
    free(l->partial);
    free(l);
    return rc;
}

/* ---- reading a log without trusting it ----
 * liblcm's reader (lcm_eventlog_read_next_event) allocates what an event's header says and
 * reads into it unchecked: a data length of 2^31 - 1 overflows its allocation and writes
 * through NULL. Logs are read here instead, in the format lcm-logger writes (lcm/eventlog.c):
 * per event, the sync word 0xEDA1DA01, the event number and timestamp (int64), the channel
 * and data lengths (int32), then the channel name and the data, all big-endian. An event
 * is accepted when its sync word is there and its lengths fit in the file (channel 1 to
 * GS_STREAM_CHANNEL_MAX - 1 = 95 bytes; LCM's own limit is 63); anything else is skipped
 * up to the next sync word and counted as one corrupt stretch; a last event cut short is
 * counted as truncated. */
#define LOG_SYNC 0xEDA1DA01u
#define LOG_HEADER 28

typedef struct {
    FILE *f;
    long long size, offset; /* bytes */
    char channel[GS_STREAM_CHANNEL_MAX];
    unsigned char *data;
    size_t cap;
    int32_t datalen;
    long corrupt, truncated; /* stretches skipped, events cut short by the end of the file */
} log_reader;

static uint32_t be32(const unsigned char *b) { return (uint32_t)b[0] << 24 | (uint32_t)b[1] << 16 | (uint32_t)b[2] << 8 | b[3]; }

static int reader_open(log_reader *r, const char *path)
{
    memset(r, 0, sizeof *r);
    r->f = fopen(path, "rb");
    if (!r->f || fseeko(r->f, 0, SEEK_END) != 0 || (r->size = ftello(r->f)) < 0 || fseeko(r->f, 0, SEEK_SET) != 0) {
        if (r->f) fclose(r->f);
        r->f = NULL;
        return -1;
    }
    return 0;
}

static void reader_close(log_reader *r)
{
    if (r->f) fclose(r->f);
    free(r->data);
    memset(r, 0, sizeof *r);
}

/* The offset of the next sync word at or after `from`, or -1 at the end of the file. */
static long long find_sync(log_reader *r, long long from)
{
    if (fseeko(r->f, from, SEEK_SET) != 0) return -1;
    uint32_t w = 0;
    long long pos = from;
    int c, have = 0;
    while ((c = getc(r->f)) != EOF) {
        w = w << 8 | (uint32_t)c;
        pos++;
        if (++have >= 4 && w == LOG_SYNC) return pos - 4;
    }
    return -1;
}

/* The next well-formed event into r->channel, r->data and r->datalen: 1, or 0 at the end
 * (corrupt stretches and a truncated tail skipped and counted), or -1 when reading fails. */
static int reader_next(log_reader *r)
{
    while (r->offset < r->size) {
        unsigned char h[LOG_HEADER];
        long long at = r->offset;
        if (r->size - at < LOG_HEADER) { r->truncated++; r->offset = r->size; return 0; }
        if (fseeko(r->f, at, SEEK_SET) != 0 || fread(h, 1, LOG_HEADER, r->f) != LOG_HEADER) return -1;
        int32_t chanlen = (int32_t)be32(h + 20), datalen = (int32_t)be32(h + 24);
        int sync = be32(h) == LOG_SYNC;
        int lengths = chanlen > 0 && chanlen < GS_STREAM_CHANNEL_MAX && datalen >= 0;
        long long end = at + LOG_HEADER + (lengths ? (long long)chanlen + datalen : 0);
        if (sync && lengths && end > r->size) {
            long long next = find_sync(r, at + 4);
            if (next < 0) { r->truncated++; r->offset = r->size; return 0; }
            r->corrupt++; /* lengths that run past the next event */
            r->offset = next;
            continue;
        }
        if (!sync || !lengths) {
            r->corrupt++;
            long long next = find_sync(r, at + 1);
            r->offset = next < 0 ? r->size : next;
            continue;
        }
        if ((size_t)datalen + 1 > r->cap) {
            unsigned char *grown = realloc(r->data, (size_t)datalen + 1);
            if (!grown) return -1;
            r->data = grown;
            r->cap = (size_t)datalen + 1;
        }
        if (fread(r->channel, 1, (size_t)chanlen, r->f) != (size_t)chanlen ||
            fread(r->data, 1, (size_t)datalen, r->f) != (size_t)datalen)
            return -1;
        r->channel[chanlen] = 0;
        r->datalen = datalen;
        r->offset = end;
        return 1;
    }
    return 0;
}

int gs_log_check(const char *path, gs_log_check_result *res, char *err, size_t errsz)
{
    memset(res, 0, sizeof *res);
    log_reader r;
    errno = 0;
    if (reader_open(&r, path)) {
        gsi_set_err(err, errsz, "%s: cannot open the LCM log (%s)", path, errno ? strerror(errno) : "error");
        return -1;
    }
    int k;
    while ((k = reader_next(&r)) > 0) res->events++;
    res->corrupt = r.corrupt;
    res->truncated = r.truncated;
    reader_close(&r);
    if (k < 0) { gsi_set_err(err, errsz, "%s: read error after %ld events", path, res->events); return -1; }
    return 0;
}

/* ---- replay ---- */

/* The prefix of channel when it ends in one of our suffixes, else 0. */
static int channel_prefix(const char *channel, char *prefix)
{
    const char *slash = strrchr(channel, '/');
    if (!slash || (size_t)(slash - channel) >= GS_STREAM_PREFIX_MAX) return 0;
    memcpy(prefix, channel, (size_t)(slash - channel));
    prefix[slash - channel] = 0;
    return gs_stream_prefix_valid(prefix) && gs_msg_channel_kind(prefix, channel) != GS_MSG_FOREIGN;
}

typedef struct {
    int nrow, cap, ncoord;
    double *time; /* nrow (s) */
    double *q;    /* nrow x ncoord (rad, m) */
} state_rows;

static int rows_push(state_rows *r, double t, const double *q)
{
    if (r->nrow == r->cap) {
        int cap = r->cap ? 2 * r->cap : 256;
        double *nt = realloc(r->time, (size_t)cap * sizeof *nt);
        if (!nt) return -1;
        r->time = nt;
        double *nq = realloc(r->q, (size_t)cap * (size_t)r->ncoord * sizeof *nq + 1);
        if (!nq) return -1;
        r->q = nq;
        r->cap = cap;
    }
    r->time[r->nrow] = t;
    memcpy(r->q + (size_t)r->nrow * r->ncoord, q, (size_t)r->ncoord * sizeof *q);
    r->nrow++;
    return 0;
}

/* The rows as an OpenSim Storage table: rotational coordinates in degrees, written
 * atomically by gs_storage_write. */
static int write_mot(const char *path, const gaitsim_model_description *d, const state_rows *r,
                     char *err, size_t errsz)
{
    gs_table *t = gs_table_create(r->nrow, r->ncoord);
    int rc = t ? 0 : -1;
    if (t) {
        t->in_degrees = 1;
        for (int c = 0; c < r->ncoord && rc == 0; c++) rc = gs_table_set_label(t, c, d->coord_name[c]);
    }
    if (rc) {
        gsi_set_err(err, errsz, "%s: out of memory", path);
    } else {
        for (int i = 0; i < r->nrow; i++) {
            t->time[i] = r->time[i];
            for (int c = 0; c < r->ncoord; c++) {
                double v = r->q[(size_t)i * r->ncoord + c];
                t->values[(size_t)i * r->ncoord + c] = d->coord_rotational[c] ? v * (180.0 / M_PI) : v;
            }
        }
        rc = gs_storage_write(path, t, 15, err, errsz);
    }
    gs_table_free(t);
    return rc;
}

int gs_replay_to_mot(const char *log_path, const char *mot_path, const gs_replay_options *opt,
                     gs_replay_result *res, char *err, size_t errsz)
{
    gs_replay_result local;
    if (!res) res = &local;
    memset(res, 0, sizeof *res);
    res->env = opt && opt->env >= 0 ? opt->env : -1;
    res->episode = opt && opt->episode >= 0 ? opt->episode : -1;
    if (opt && opt->prefix) {
        if (!gs_stream_prefix_valid(opt->prefix)) {
            gsi_set_err(err, errsz, "prefix \"%s\": expected 1 to %d characters of A-Z a-z 0-9 _ . -",
                    opt->prefix, GS_STREAM_PREFIX_MAX - 1);
            return -1;
        }
        strcpy(res->prefix, opt->prefix);
    }
    errno = 0;
    log_reader log;
    if (reader_open(&log, log_path)) {
        gsi_set_err(err, errsz, "%s: cannot open the LCM log (%s)", log_path, errno ? strerror(errno) : "error");
        return -1;
    }
    gs_msg model = { .kind = GS_MSG_FOREIGN };
    state_rows rows = { .ncoord = -1 };
    int rc = -1, got;
    while ((got = reader_next(&log)) > 0) {
        res->events++;
        const char *chan = log.channel;
        if (!res->prefix[0]) channel_prefix(chan, res->prefix);
        gs_msg msg;
        int kind = res->prefix[0] ? gs_msg_decode(res->prefix, chan, log.data, log.datalen, &msg, NULL) : 0;
        if (kind < 0) { res->malformed++; continue; }
        if (kind == GS_MSG_MODEL) {
            gs_msg_free(&model);
            model = msg;
            continue;
        }
        if (kind == GS_MSG_SIM_STATE) {
            const gaitsim_sim_state *st = &msg.u.sim_state;
            if (res->env < 0) res->env = st->env;
            if (st->env == res->env && res->episode < 0) res->episode = st->episode;
            if (rows.ncoord < 0 && st->env == res->env && st->episode == res->episode) rows.ncoord = st->ncoord;
            int mine = st->env == res->env && st->episode == res->episode && st->ncoord == rows.ncoord &&
                       isfinite(st->time) && (rows.nrow == 0 || st->time > rows.time[rows.nrow - 1]);
            int finite = 1;
            for (int c = 0; mine && c < st->ncoord; c++) finite &= isfinite(st->q[c]) != 0;
            if (!mine) res->other++;
            else if (!finite) res->nonfinite++;
            else if (rows_push(&rows, st->time, st->q)) {
                gsi_set_err(err, errsz, "%s: out of memory after %d states", log_path, rows.nrow);
                gs_msg_free(&msg);
                goto done;
            }
        }
        gs_msg_free(&msg);
    }
    res->corrupt = log.corrupt;
    res->truncated = log.truncated;
    if (got < 0) {
        gsi_set_err(err, errsz, "%s: read error after %ld events", log_path, res->events);
        goto done;
    }
    res->rows = rows.nrow;
    res->ncoord = rows.ncoord > 0 ? rows.ncoord : 0;
    if (rows.nrow == 0) {
        gsi_set_err(err, errsz, "%s: no %s/SIM_STATE message%s to replay (%ld events read, %ld malformed, "
                "%ld corrupt stretches skipped%s)", log_path, res->prefix[0] ? res->prefix : "PREFIX",
                res->env >= 0 ? " of the chosen environment" : "", res->events, res->malformed, res->corrupt,
                res->truncated ? ", the last event cut short" : "");
        goto done;
    }
    if (model.kind != GS_MSG_MODEL) {
        gsi_set_err(err, errsz, "%s: no %s/MODEL message: the .mot needs the coordinate names (record "
                "with gaitsim-monitor --log, which asks the run for its model)", log_path, res->prefix);
        goto done;
    }
    if (model.u.model.ncoord != rows.ncoord) {
        gsi_set_err(err, errsz, "%s: the model description names %d coordinates, the states carry %d",
                log_path, model.u.model.ncoord, rows.ncoord);
        goto done;
    }
    rc = write_mot(mot_path, &model.u.model, &rows, err, errsz);
done:
    reader_close(&log);
    gs_msg_free(&model);
    free(rows.time);
    free(rows.q);
    return rc;
}
