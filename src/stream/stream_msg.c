/* stream_msg.c: checked decoding of gaitsim's LCM messages (gaitsim/stream_msg.h). */
#include "gaitsim/stream_msg.h"

#include <stdlib.h>
#include <string.h>

/* Wire layout of each type after its 8-byte fingerprint, one token per field in .lcm
 * order (LCM's encoding: big-endian, no padding; a string is an int32 length that counts
 * the terminating NUL, then the bytes and the NUL). Types: l int64, i int32, b int8 or
 * boolean, d double, s string. "i=a" keeps the int32 as count a; "[a]" is a dimension of
 * count a, "[3]" a fixed one. The round-trip tests decode every type through these, so a
 * layout that disagrees with its .lcm file fails them. */
static const char *const layouts[GS_MSG_NKIND] = {
    [GS_MSG_SIM_STATE] = "l d i i i=a d[a] d[a] d[3] d[4] d[3] i=b d[b] d[b] d[b] d[b] "
                         "i=c d[c][3] d[c][3] i=e b[e]",
    [GS_MSG_EVENT] = "l b i i d s b s s",
    [GS_MSG_TRAIN] = "l i l d d i=a s[a] d[a] i=b s[b] d[b] d d d",
    [GS_MSG_EVAL] = "l i i i=a s[a] i=b s[b] i[a][b] i[a][b]",
    [GS_MSG_MODEL] = "l s s d i=a s[a] b[a] i=b s[b] i=c s[c] i=d s[d] i=e s[e] i=f s[f]",
    [GS_MSG_MODEL_REQUEST] = "l s",
};

static int64_t type_hash(gs_msg_kind kind)
{
    switch (kind) {
    case GS_MSG_SIM_STATE: return __gaitsim_sim_state_get_hash();
    case GS_MSG_EVENT: return __gaitsim_episode_event_get_hash();
    case GS_MSG_TRAIN: return __gaitsim_train_progress_get_hash();
    case GS_MSG_EVAL: return __gaitsim_eval_progress_get_hash();
    case GS_MSG_MODEL: return __gaitsim_model_description_get_hash();
    case GS_MSG_MODEL_REQUEST: return __gaitsim_model_request_get_hash();
    default: return 0;
    }
}

static uint64_t read_be(const unsigned char *p, int bytes)
{
    uint64_t v = 0;
    for (int k = 0; k < bytes; k++) v = v << 8 | p[k];
    return v;
}

/* Walks `layout` over data[8..len); 1 when every field fits and the bytes end exactly
 * with the last field. Counts must lie in [0, len], so no decoder allocation can exceed a
 * few times the message size. */
static int layout_fits(const char *layout, const unsigned char *data, int64_t len)
{
    int64_t pos = 8, count[26] = {0};
    const char *c = layout;
    while (*c) {
        if (*c == ' ') { c++; continue; }
        char type = *c++;
        int keep = -1;
        if (*c == '=') { keep = c[1] - 'a'; c += 2; }
        int64_t n = 1;
        while (*c == '[') {
            c++;
            if (*c >= 'a' && *c <= 'z') n *= count[*c++ - 'a'];
            else n *= strtol(c, (char **)&c, 10);
            c++; /* ']' */
        }
        if (type == 's') {
            for (int64_t k = 0; k < n; k++) {
                if (len - pos < 4) return 0;
                int64_t slen = (int32_t)read_be(data + pos, 4);
                pos += 4;
                if (slen < 1 || slen > len - pos || data[pos + slen - 1] != 0) return 0;
                pos += slen;
            }
            continue;
        }
        int size = type == 'l' || type == 'd' ? 8 : type == 'i' ? 4 : 1;
        if (n > (len - pos) / size) return 0;
        if (keep >= 0) {
            int64_t v = (int32_t)read_be(data + pos, 4);
            if (v < 0 || v > len) return 0;
            count[keep] = v;
        }
        pos += n * size;
    }
    return pos == len;
}

int gs_msg_valid(gs_msg_kind kind, const void *data, int len)
{
    if (kind <= GS_MSG_FOREIGN || kind >= GS_MSG_NKIND || !data || len < 8) return 0;
    if (read_be(data, 8) != (uint64_t)type_hash(kind)) return 0;
    return layout_fits(layouts[kind], data, len);
}

gs_msg_kind gs_msg_channel_kind(const char *prefix, const char *channel)
{
    size_t n = strlen(prefix);
    if (strncmp(channel, prefix, n) || channel[n] != '/') return GS_MSG_FOREIGN;
    for (int k = GS_MSG_FOREIGN + 1; k < GS_MSG_NKIND; k++)
        if (!strcmp(channel + n + 1, gs_msg_suffix(k))) return k;
    return GS_MSG_FOREIGN;
}

static int decode_kind(gs_msg_kind kind, const void *data, int len, gs_msg *out)
{
    switch (kind) {
    case GS_MSG_SIM_STATE: return gaitsim_sim_state_decode(data, 0, len, &out->u.sim_state);
    case GS_MSG_EVENT: return gaitsim_episode_event_decode(data, 0, len, &out->u.event);
    case GS_MSG_TRAIN: return gaitsim_train_progress_decode(data, 0, len, &out->u.train);
    case GS_MSG_EVAL: return gaitsim_eval_progress_decode(data, 0, len, &out->u.eval);
    case GS_MSG_MODEL: return gaitsim_model_description_decode(data, 0, len, &out->u.model);
    case GS_MSG_MODEL_REQUEST: return gaitsim_model_request_decode(data, 0, len, &out->u.request);
    default: return -1;
    }
}

int gs_msg_decode(const char *prefix, const char *channel, const void *data, int len,
                  gs_msg *out, gs_msg_counts *counts)
{
    memset(out, 0, sizeof *out);
    gs_msg_kind kind = gs_msg_channel_kind(prefix, channel);
    if (kind == GS_MSG_FOREIGN) {
        if (counts) counts->count[GS_MSG_FOREIGN]++;
        return GS_MSG_FOREIGN;
    }
    /* After gs_msg_valid the generated decoder cannot fail half way (which would leak
     * and leave pointers unset), except for lack of memory. */
    if (!gs_msg_valid(kind, data, len) || decode_kind(kind, data, len, out) != len) {
        if (counts) counts->malformed++;
        return -1;
    }
    out->kind = kind;
    if (counts) counts->count[kind]++;
    return kind;
}

void gs_msg_free(gs_msg *m)
{
    switch (m->kind) {
    case GS_MSG_SIM_STATE: gaitsim_sim_state_decode_cleanup(&m->u.sim_state); break;
    case GS_MSG_EVENT: gaitsim_episode_event_decode_cleanup(&m->u.event); break;
    case GS_MSG_TRAIN: gaitsim_train_progress_decode_cleanup(&m->u.train); break;
    case GS_MSG_EVAL: gaitsim_eval_progress_decode_cleanup(&m->u.eval); break;
    case GS_MSG_MODEL: gaitsim_model_description_decode_cleanup(&m->u.model); break;
    case GS_MSG_MODEL_REQUEST: gaitsim_model_request_decode_cleanup(&m->u.request); break;
    default: break;
    }
    m->kind = GS_MSG_FOREIGN;
}
