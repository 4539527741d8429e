/* stream.c: the LCM publisher of a run (gaitsim/stream.h) and its flags; the channel names
 * are stream_channel.c's. */
#include "gaitsim/stream.h"
#include "gaitsim/stream_msg.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "base/error.h"

/* Messages waiting for the sender thread. A full queue drops the new message (counted):
 * the run never waits for the network. */
#define GS_STREAM_QUEUE 64
/* How long the sender thread sleeps when the queue is empty (ns): the publishing thread
 * never signals it, so publishing costs no wake-up. */
#define GS_STREAM_SENDER_NAP_NS 2000000L

typedef struct {
    gs_msg_kind kind;
    int len, cap;          /* bytes used, allocated */
    unsigned char *data;
} queued_msg;

struct gs_stream {
    lcm_t *lcm;
    char prefix[GS_STREAM_PREFIX_MAX];
    char channel[GS_MSG_NKIND][GS_STREAM_CHANNEL_MAX]; /* PREFIX/SUFFIX by kind */
    double period;          /* s of simulated time between states; 0: no limit */
    int env;                /* the environment whose state streams */
    int have_last;          /* a state was published */
    double last_t;          /* simulated time of the last published state (s) */
    double next_due;        /* next multiple of period after last_t (s) */
    unsigned char *model;   /* encoded model_description, NULL until described */
    int model_len;          /* bytes */
    int request_pending;    /* a model_request arrived since the last answer */
    double last_poll;       /* monotonic wall clock of the last automatic poll (s) */
    lcm_t *ctl;             /* where model requests arrive: lcm, or a udpm twin on port + 1 */
    lcm_subscription_t *request_sub;

    /* Sending. With a network provider a sender thread calls lcm_publish: the publishing
     * thread encodes into queue[head % GS_STREAM_QUEUE] and advances head; the sender
     * sends and advances tail (single producer, single consumer). memq:// sends inline. */
    int async;
    pthread_t sender;
    int sender_running;
    atomic_int stop;
    atomic_uint head, tail;
    queued_msg queue[GS_STREAM_QUEUE];
    queued_msg inline_msg;   /* the buffer of inline sends */
    atomic_long sent[GS_MSG_NKIND], failed, dropped;
    atomic_int warned;       /* the first send failure was reported */
    long requests, skipped_states;
    gs_stream_counts counts; /* snapshot returned by gs_stream_get_counts */

    double *zeros;          /* nzeros zeros, sent for NULL arrays */
    size_t nzeros;
    double **rows;          /* 2 * nrows row pointers for the nfoot x 3 arrays */
    int nrows;
};

/* Tolerance on simulated time when comparing with the next due instant (s): step times
 * summed from 1 ms increments drift by far less. */
#define GS_STREAM_TIME_EPS 1e-9

const char gs_stream_flags_usage[] =
    "  --lcm [URL]        stream over LCM (URL default: LCM's own, honours LCM_DEFAULT_URL)\n"
    "  --lcm-hz RATE      sim_state messages per simulated second (default 50; 0: every step)\n"
    "  --lcm-prefix P     channel prefix (default " GS_STREAM_DEFAULT_PREFIX ")\n"
    "  --lcm-env N        environment whose state is streamed (default 0)\n"
    "  --lcm-required     stop when LCM cannot start (default: warn, run without it)\n";

static double monotonic_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* Wall time between the polls the publish functions make (s): a request is answered
 * within this, and a 50 Hz stream polls at most every few states. */
#define GS_STREAM_POLL_S 0.05

static int64_t wall_utime(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

int gs_stream_request_url(const char *url, char *out, size_t n)
{
    if (!url || !*url) url = getenv("LCM_DEFAULT_URL");
    if (!url || !*url) url = "udpm://";
    if (strncmp(url, "udpm://", 7)) return 0;
    const char *net = url + 7, *opts = strchr(net, '?');
    size_t netlen = opts ? (size_t)(opts - net) : strlen(net);
    char addr[128] = "239.255.76.67";
    long port = 7667;
    const char *colon = memchr(net, ':', netlen);
    size_t addrlen = colon ? (size_t)(colon - net) : netlen;
    if (addrlen >= sizeof addr) return -1;
    if (addrlen) { memcpy(addr, net, addrlen); addr[addrlen] = 0; }
    if (colon && colon + 1 < net + netlen) {
        char *end;
        port = strtol(colon + 1, &end, 10);
        if (end != net + netlen || port <= 0 || port >= 65535) return -1;
    }
    int len = snprintf(out, n, "udpm://%s:%ld%s", addr, port + 1, opts ? opts : "");
    return (len < 0 || (size_t)len >= n) ? -1 : 1;
}

/* ---- flags ---- */

static int parse_double(const char *s, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end || errno || !isfinite(v)) return -1;
    *out = v;
    return 0;
}

int gs_stream_parse_flag(gs_stream_flags *f, int argc, char **argv, int *i, char *err, size_t errsz)
{
    const char *a = argv[*i];
    const char *next = *i + 1 < argc ? argv[*i + 1] : NULL;
    if (!strcmp(a, "--lcm")) {
        f->enabled = 1;
        if (next && strstr(next, "://")) { f->url = next; (*i)++; }
        return 1;
    }
    int is_hz = !strcmp(a, "--lcm-hz"), is_prefix = !strcmp(a, "--lcm-prefix");
    int is_env = !strcmp(a, "--lcm-env");
    if (!strcmp(a, "--lcm-required")) { f->enabled = f->required = 1; return 1; }
    if (!is_hz && !is_prefix && !is_env) return 0;
    if (!next) { gsi_set_err(err, errsz, "%s: expected a value after it", a); return -1; }
    f->enabled = 1;
    (*i)++;
    if (is_hz) {
        double hz;
        if (parse_double(next, &hz) || hz < 0) {
            gsi_set_err(err, errsz, "--lcm-hz %s: expected a rate >= 0 (messages per simulated second)", next);
            return -1;
        }
        f->hz = hz;
    } else if (is_prefix) {
        if (!gs_stream_prefix_valid(next)) {
            gsi_set_err(err, errsz, "--lcm-prefix %s: expected 1 to %d characters of A-Z a-z 0-9 _ . -",
                    next, GS_STREAM_PREFIX_MAX - 1);
            return -1;
        }
        f->prefix = next;
    } else {
        double env;
        if (parse_double(next, &env) || env < 0 || env != floor(env) || env > 1e9) {
            gsi_set_err(err, errsz, "--lcm-env %s: expected an environment index >= 0", next);
            return -1;
        }
        f->env = (int)env;
    }
    return 1;
}

/* ---- sending ---- */

/* Counts the outcome of one lcm_publish (rc 0: sent); either thread may call it. */
static void note_sent(gs_stream *s, gs_msg_kind kind, int rc)
{
    if (rc == 0) { atomic_fetch_add(&s->sent[kind], 1); return; }
    atomic_fetch_add(&s->failed, 1);
    if (!atomic_exchange(&s->warned, 1))
        fprintf(stderr, "gaitsim: warning: LCM: sending on %s failed (%s); the run goes on, "
                "failures are counted\n", s->channel[kind], errno ? strerror(errno) : "unknown error");
}

static void *sender_main(void *arg)
{
    gs_stream *s = arg;
    for (;;) {
        unsigned tail = atomic_load_explicit(&s->tail, memory_order_relaxed);
        if (tail == atomic_load_explicit(&s->head, memory_order_acquire)) {
            if (atomic_load(&s->stop)) break;
            struct timespec nap = { 0, GS_STREAM_SENDER_NAP_NS };
            nanosleep(&nap, NULL);
            continue;
        }
        queued_msg *q = &s->queue[tail % GS_STREAM_QUEUE];
        note_sent(s, q->kind, lcm_publish(s->lcm, s->channel[q->kind], q->data, (unsigned)q->len));
        atomic_store_explicit(&s->tail, tail + 1, memory_order_release);
    }
    return NULL;
}

/* A buffer of len bytes for the next message: a free queue slot, or the inline buffer.
 * NULL when the queue is full (the message is dropped) or memory is short (failed). */
static queued_msg *reserve(gs_stream *s, int len)
{
    queued_msg *q = &s->inline_msg;
    if (s->async) {
        unsigned head = atomic_load_explicit(&s->head, memory_order_relaxed);
        if (head - atomic_load_explicit(&s->tail, memory_order_acquire) >= GS_STREAM_QUEUE) {
            atomic_fetch_add(&s->dropped, 1);
            return NULL;
        }
        q = &s->queue[head % GS_STREAM_QUEUE];
    }
    if (len > q->cap) {
        unsigned char *d = realloc(q->data, (size_t)len);
        if (!d) { atomic_fetch_add(&s->failed, 1); return NULL; }
        q->data = d;
        q->cap = len;
    }
    q->len = len;
    return q;
}

/* Sends the message written into q (from reserve): hands it to the sender thread, or
 * publishes it now. Returns 0, -1 when an inline send failed. */
static int commit(gs_stream *s, queued_msg *q, gs_msg_kind kind)
{
    q->kind = kind;
    if (s->async) {
        atomic_fetch_add_explicit(&s->head, 1, memory_order_release);
        return 0;
    }
    int rc = lcm_publish(s->lcm, s->channel[kind], q->data, (unsigned)q->len);
    note_sent(s, kind, rc);
    return rc == 0 ? 0 : -1;
}

static int send_bytes(gs_stream *s, gs_msg_kind kind, const void *data, int len)
{
    queued_msg *q = reserve(s, len);
    if (!q) return -1;
    memcpy(q->data, data, (size_t)len);
    return commit(s, q, kind);
}

/* Encodes a message of the generated type for `kind` and sends it. */
static int send_msg(gs_stream *s, gs_msg_kind kind, const void *msg)
{
    int len = kind == GS_MSG_SIM_STATE ? gaitsim_sim_state_encoded_size(msg)
            : kind == GS_MSG_EVENT ? gaitsim_episode_event_encoded_size(msg)
            : kind == GS_MSG_TRAIN ? gaitsim_train_progress_encoded_size(msg)
            : gaitsim_eval_progress_encoded_size(msg);
    queued_msg *q = reserve(s, len);
    if (!q) return -1;
    int n = kind == GS_MSG_SIM_STATE ? gaitsim_sim_state_encode(q->data, 0, len, msg)
          : kind == GS_MSG_EVENT ? gaitsim_episode_event_encode(q->data, 0, len, msg)
          : kind == GS_MSG_TRAIN ? gaitsim_train_progress_encode(q->data, 0, len, msg)
          : gaitsim_eval_progress_encode(q->data, 0, len, msg);
    if (n != len) { atomic_fetch_add(&s->failed, 1); return -1; }
    return commit(s, q, kind);
}

void gs_stream_close(gs_stream *s)
{
    if (!s) return;
    if (s->sender_running) {
        atomic_store(&s->stop, 1);
        pthread_join(s->sender, NULL);
    }
    const gs_stream_counts *c = gs_stream_get_counts(s);
    long total = c->failed + c->dropped;
    for (int k = 0; k < GS_MSG_NKIND; k++) total += c->published[k];
    if (c->failed || c->dropped)
        fprintf(stderr, "gaitsim: warning: LCM: of %ld messages on %s/*, %ld could not be sent and %ld "
                "were dropped (queue full)\n", total, s->prefix, c->failed, c->dropped);
    if (s->ctl && s->request_sub) lcm_unsubscribe(s->ctl, s->request_sub);
    if (s->ctl && s->ctl != s->lcm) lcm_destroy(s->ctl);
    if (s->lcm) lcm_destroy(s->lcm);
    for (int i = 0; i < GS_STREAM_QUEUE; i++) free(s->queue[i].data);
    free(s->inline_msg.data);
    free(s->model);
    free(s->zeros);
    free(s->rows);
    free(s);
}

void gs_stream_set_env(gs_stream *s, int env) { if (s) s->env = env; }
lcm_t *gs_stream_lcm(gs_stream *s) { return s ? s->lcm : NULL; }
const char *gs_stream_prefix(const gs_stream *s) { return s ? s->prefix : NULL; }

const gs_stream_counts *gs_stream_get_counts(gs_stream *s)
{
    if (!s) return NULL;
    for (int k = 0; k < GS_MSG_NKIND; k++) s->counts.published[k] = atomic_load(&s->sent[k]);
    s->counts.failed = atomic_load(&s->failed);
    s->counts.dropped = atomic_load(&s->dropped);
    s->counts.requests = s->requests;
    s->counts.skipped_states = s->skipped_states;
    return &s->counts;
}

/* ---- open, close ---- */

static void on_model_request(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    gs_stream *s = user;
    gs_msg msg;
    if (gs_msg_decode(s->prefix, channel, rbuf->data, (int)rbuf->data_size, &msg, NULL) ==
        GS_MSG_MODEL_REQUEST)
        s->request_pending = 1;
    gs_msg_free(&msg);
}

gs_stream *gs_stream_open(const char *url, const char *prefix, double state_hz, int required,
                          char *err, size_t errsz)
{
    char local[256];
    if (!err || !errsz) { err = local; errsz = sizeof local; }
    err[0] = 0;
    if (!prefix) prefix = GS_STREAM_DEFAULT_PREFIX;
    const char *effective = (url && *url) ? url : getenv("LCM_DEFAULT_URL");
    if (!effective || !*effective) effective = "udpm://";
    const char *shown = strcmp(effective, "udpm://") ? effective : "LCM's default udpm://239.255.76.67:7667";
    gs_stream *s = NULL;
    if (!gs_stream_prefix_valid(prefix)) {
        gsi_set_err(err, errsz, "LCM prefix \"%s\": expected 1 to %d characters of A-Z a-z 0-9 _ . -",
                prefix, GS_STREAM_PREFIX_MAX - 1);
        goto fail;
    }
    if (!(state_hz >= 0) || !isfinite(state_hz)) {
        gsi_set_err(err, errsz, "LCM state rate %g: expected a rate >= 0 Hz", state_hz);
        goto fail;
    }
    s = calloc(1, sizeof *s);
    if (!s) { gsi_set_err(err, errsz, "LCM: out of memory"); goto fail; }
    s->lcm = lcm_create((url && *url) ? url : NULL);
    if (!s->lcm) {
        gsi_set_err(err, errsz,
                "LCM: cannot start a provider for %s (a bad URL, or no network or multicast "
                "route: try --lcm udpm://239.255.76.67:7667?ttl=0 with a multicast route on lo, "
                "see docs/lcm.md)", shown);
        goto fail;
    }
    strcpy(s->prefix, prefix);
    for (int k = 0; k < GS_MSG_NKIND; k++) gs_stream_channel(s->channel[k], GS_STREAM_CHANNEL_MAX, prefix, k);
    s->period = state_hz > 0 ? 1.0 / state_hz : 0;
    /* Listening on the stream's own udpm port would deliver every state we send back to
     * us (a copy and a thread wake-up per message, doubling the cost of publishing), so
     * requests come on a twin URL with the port one higher. */
    char ctl_url[256];
    int twin = gs_stream_request_url(url, ctl_url, sizeof ctl_url);
    if (twin < 0) {
        gsi_set_err(err, errsz, "LCM URL %s: expected udpm://ADDRESS:PORT[?options]", shown);
        goto fail;
    }
    s->ctl = twin ? lcm_create(ctl_url) : s->lcm;
    if (!s->ctl) {
        gsi_set_err(err, errsz, "LCM: cannot listen for model requests on %s", ctl_url);
        goto fail;
    }
    s->request_sub = lcm_subscribe(s->ctl, s->channel[GS_MSG_MODEL_REQUEST], on_model_request, s);
    if (!s->request_sub) {
        gsi_set_err(err, errsz, "LCM: cannot subscribe to %s on %s", s->channel[GS_MSG_MODEL_REQUEST],
                twin ? ctl_url : shown);
        goto fail;
    }
    s->async = strncmp(effective, "memq://", 7) != 0;
    if (s->async) {
        if (pthread_create(&s->sender, NULL, sender_main, s) != 0) {
            gsi_set_err(err, errsz, "LCM: cannot start the sender thread");
            goto fail;
        }
        s->sender_running = 1;
    }
    return s;
fail:
    gs_stream_close(s);
    if (!required) fprintf(stderr, "gaitsim: warning: %s; the run goes on without streaming\n", err);
    return NULL;
}

gs_stream *gs_stream_open_flags(const gs_stream_flags *f, char *err, size_t errsz)
{
    if (!f->enabled) return NULL;
    gs_stream *s = gs_stream_open(f->url, f->prefix, f->hz, f->required, err, errsz);
    gs_stream_set_env(s, f->env);
    return s;
}

/* ---- publishing ---- */

static int send_model(gs_stream *s)
{
    return send_bytes(s, GS_MSG_MODEL, s->model, s->model_len);
}

int gs_stream_poll(gs_stream *s)
{
    if (!s) return 0;
    int handled = 0;
    /* A bounded number per call: a flood of requests cannot hold the run. */
    while (handled < 16 && lcm_handle_timeout(s->ctl, 0) > 0) handled++;
    if (s->request_pending && s->model) {
        s->request_pending = 0;
        if (send_model(s) == 0) s->requests++;
    }
    return handled;
}

/* The publish functions' poll: at most every GS_STREAM_POLL_S of wall time. */
static void poll_now_and_then(gs_stream *s)
{
    double t = monotonic_s();
    if (t - s->last_poll < GS_STREAM_POLL_S) return;
    s->last_poll = t;
    gs_stream_poll(s);
}

int gs_stream_describe(gs_stream *s, const gs_model *m, int nfoot, const char *const *foot_names,
                       int nreward, const char *const *reward_names)
{
    if (!s) return 0;
    int nc = m->ncoord, nm = m->nmuscle, nb = m->nbody;
    char **names = calloc((size_t)(nc + nm + nb) + 1, sizeof *names);
    int8_t *rot = calloc((size_t)nc + 1, 1);
    int rc = -1;
    if (!names || !rot) goto done;
    for (int i = 0; i < nc; i++) {
        names[i] = (char *)m->coords[i].name;
        rot[i] = m->coords[i].motion == GS_COORD_ROTATIONAL;
    }
    for (int i = 0; i < nm; i++) names[nc + i] = (char *)m->muscles[i].name;
    for (int i = 0; i < nb; i++) names[nc + nm + i] = (char *)m->bodies[i].name;
    /* The generated encoder only reads these arrays; the casts drop const for its types. */
    gaitsim_model_description d = {
        .utime = wall_utime(), .model_name = (char *)m->name, .model_path = (char *)m->path,
        .state_hz = s->period > 0 ? 1.0 / s->period : 0,
        .ncoord = nc, .coord_name = names, .coord_rotational = rot,
        .nmuscle = nm, .muscle_name = names + nc,
        .nbody = nb, .body_name = names + nc + nm,
        .nfoot = nfoot, .foot_name = (char **)foot_names,
        .ncontact = nfoot, .contact_name = (char **)foot_names, /* one contact flag per foot */
        .nreward = nreward, .reward_name = (char **)reward_names,
    };
    int len = gaitsim_model_description_encoded_size(&d);
    unsigned char *buf = malloc((size_t)len);
    if (!buf || gaitsim_model_description_encode(buf, 0, len, &d) != len) { free(buf); goto done; }
    free(s->model);
    s->model = buf;
    s->model_len = len;
    s->request_pending = 0;
    rc = send_model(s);
done:
    free(names);
    free(rot);
    return rc;
}

int gs_stream_state_due(const gs_stream *s, int env, double t)
{
    if (!s || env != s->env) return 0;
    if (!s->have_last || s->period <= 0 || t < s->last_t) return 1;
    return t >= s->next_due - GS_STREAM_TIME_EPS;
}

/* n zeros, for arrays the caller did not give. NULL when out of memory. */
static double *zeros(gs_stream *s, size_t n)
{
    if (n > s->nzeros) {
        double *z = calloc(n, sizeof *z);
        if (!z) return NULL;
        free(s->zeros);
        s->zeros = z;
        s->nzeros = n;
    }
    return s->zeros;
}

int gs_stream_publish_state(gs_stream *s, const gs_stream_sim_state *st)
{
    if (!gs_stream_state_due(s, st->env, st->time)) {
        if (s) s->skipped_states++;
        return 0;
    }
    int nc = st->ncoord > 0 ? st->ncoord : 0, nm = st->nmuscle > 0 ? st->nmuscle : 0;
    int nf = st->nfoot > 0 ? st->nfoot : 0, nk = st->ncontact > 0 ? st->ncontact : 0;
    size_t nz = (size_t)(nc > nm ? nc : nm);
    if ((size_t)nf * 3 > nz) nz = (size_t)nf * 3;
    if ((size_t)nk > nz * sizeof(double)) nz = (size_t)nk;
    double *z = zeros(s, nz + 1);
    if (nf > s->nrows) {
        double **r = realloc(s->rows, 2 * (size_t)nf * sizeof *r);
        if (!r) z = NULL; else { s->rows = r; s->nrows = nf; }
    }
    if (!z) { atomic_fetch_add(&s->failed, 1); return -1; }
    for (int f = 0; f < nf; f++) {
        s->rows[f] = (double *)(st->grf ? st->grf + 3 * f : z);
        s->rows[nf + f] = (double *)(st->cop ? st->cop + 3 * f : z);
    }
    /* The generated encoder only reads these arrays; the casts drop const for its types. */
#define GS_ARR(p) ((double *)((p) ? (p) : z))
    gaitsim_sim_state msg = {
        .utime = wall_utime(), .time = st->time, .env = st->env, .episode = st->episode,
        .ncoord = nc, .q = GS_ARR(st->q), .qdot = GS_ARR(st->qdot),
        .nmuscle = nm, .excitation = GS_ARR(st->excitation), .activation = GS_ARR(st->activation),
        .fiber_length = GS_ARR(st->fiber_length), .tendon_force = GS_ARR(st->tendon_force),
        .nfoot = nf, .grf = s->rows, .cop = s->rows + nf,
        .ncontact = nk, .contact = (int8_t *)(st->contact ? (const void *)st->contact : (const void *)z),
    };
#undef GS_ARR
    memcpy(msg.pelvis_pos, st->pelvis_pos, sizeof msg.pelvis_pos);
    memcpy(msg.pelvis_quat, st->pelvis_quat, sizeof msg.pelvis_quat);
    memcpy(msg.pelvis_vel, st->pelvis_vel, sizeof msg.pelvis_vel);
    s->have_last = 1;
    s->last_t = st->time;
    s->next_due = s->period > 0 ? (floor((st->time + GS_STREAM_TIME_EPS) / s->period) + 1) * s->period : 0;
    int rc = send_msg(s, GS_MSG_SIM_STATE, &msg);
    poll_now_and_then(s);
    return rc == 0 ? 1 : -1;
}

int gs_stream_event(gs_stream *s, const gs_stream_event_info *e)
{
    if (!s) return 0;
    gaitsim_episode_event msg = {
        .utime = wall_utime(), .kind = (int8_t)e->kind, .env = e->env, .episode = e->episode,
        .time = e->time, .cause = (char *)(e->cause ? e->cause : ""), .survived = e->survived != 0,
        .controller = (char *)(e->controller ? e->controller : ""),
        .condition = (char *)(e->condition ? e->condition : ""),
    };
    int rc = send_msg(s, GS_MSG_EVENT, &msg);
    poll_now_and_then(s);
    return rc;
}

int gs_stream_episode_start(gs_stream *s, int env, int episode)
{
    gs_stream_event_info e = { .kind = GAITSIM_EPISODE_EVENT_START, .env = env, .episode = episode };
    return gs_stream_event(s, &e);
}

int gs_stream_episode_fall(gs_stream *s, int env, int episode, double t, const char *cause)
{
    gs_stream_event_info e = { .kind = GAITSIM_EPISODE_EVENT_FALL, .env = env, .episode = episode,
                               .time = t, .cause = cause };
    return gs_stream_event(s, &e);
}

int gs_stream_episode_end(gs_stream *s, int env, int episode, double t, int survived)
{
    gs_stream_event_info e = { .kind = GAITSIM_EPISODE_EVENT_END, .env = env, .episode = episode,
                               .time = t, .survived = survived };
    return gs_stream_event(s, &e);
}

int gs_stream_train(gs_stream *s, const gs_stream_train_info *p)
{
    if (!s) return 0;
    double *z = zeros(s, (size_t)(p->nreward > p->nloss ? p->nreward : p->nloss) + 1);
    if (!z) { atomic_fetch_add(&s->failed, 1); return -1; }
    gaitsim_train_progress msg = {
        .utime = wall_utime(), .update = p->update, .samples = p->samples,
        .samples_per_second = p->samples_per_second, .wall_time = p->wall_time,
        .nreward = p->nreward, .reward_name = (char **)p->reward_names,
        .reward = (double *)(p->rewards ? p->rewards : z),
        .nloss = p->nloss, .loss_name = (char **)p->loss_names,
        .loss = (double *)(p->losses ? p->losses : z),
        .kl = p->kl, .entropy = p->entropy, .mean_episode_length = p->mean_episode_length,
    };
    int rc = send_msg(s, GS_MSG_TRAIN, &msg);
    poll_now_and_then(s);
    return rc;
}

int gs_stream_eval(gs_stream *s, const gs_stream_eval_info *p)
{
    if (!s) return 0;
    int nr = p->ncontroller > 0 ? p->ncontroller : 0, nc = p->ncondition > 0 ? p->ncondition : 0;
    int32_t **rows = calloc(2 * (size_t)nr + 1, sizeof *rows);
    int32_t *cells = calloc(2 * (size_t)nr * (size_t)nc + 1, sizeof *cells);
    int rc = -1;
    if (rows && cells) {
        for (int r = 0; r < nr; r++) {
            rows[r] = cells + (size_t)r * nc;
            rows[nr + r] = cells + ((size_t)nr + r) * nc;
            for (int c = 0; c < nc; c++) {
                rows[r][c] = p->done ? p->done[r * nc + c] : 0;
                rows[nr + r][c] = p->survived ? p->survived[r * nc + c] : 0;
            }
        }
        gaitsim_eval_progress msg = {
            .utime = wall_utime(), .trials_done = p->trials_done, .trials_total = p->trials_total,
            .ncontroller = nr, .controller = (char **)p->controllers,
            .ncondition = nc, .condition = (char **)p->conditions,
            .done = rows, .survived = rows + nr,
        };
        rc = send_msg(s, GS_MSG_EVAL, &msg);
    } else {
        atomic_fetch_add(&s->failed, 1);
    }
    free(rows);
    free(cells);
    poll_now_and_then(s);
    return rc;
}
