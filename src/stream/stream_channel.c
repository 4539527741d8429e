/* stream_channel.c: the names of gaitsim's LCM channels, PREFIX/SUFFIX, shared by the
 * publisher (stream.c) and the receiving side (stream_msg.c) (gaitsim/stream.h). */
#include "gaitsim/stream.h"

#include <stdio.h>
#include <string.h>

static const char *const suffixes[GS_MSG_NKIND] = {
    "FOREIGN", "SIM_STATE", "EVENT", "TRAIN", "EVAL", "MODEL", "MODEL_REQUEST"
};

const char *gs_msg_suffix(gs_msg_kind kind)
{
    return (kind >= 0 && kind < GS_MSG_NKIND) ? suffixes[kind] : suffixes[0];
}

int gs_stream_channel(char *out, size_t n, const char *prefix, gs_msg_kind kind)
{
    int len = snprintf(out, n, "%s/%s", prefix, gs_msg_suffix(kind));
    return (len < 0 || (size_t)len >= n) ? -1 : 0;
}

int gs_stream_prefix_valid(const char *prefix)
{
    size_t n = prefix ? strlen(prefix) : 0;
    if (n == 0 || n >= GS_STREAM_PREFIX_MAX) return 0;
    for (size_t i = 0; i < n; i++) {
        char c = prefix[i];
        int ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                 c == '_' || c == '.' || c == '-';
        if (!ok) return 0;
    }
    return 1;
}
