/* term.c: terminal width and progress lines that fit it (include/gaitsim/term.h). */
#include "gaitsim/term.h"

#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <unistd.h>

int gs_term_columns(int fd)
{
    if (!isatty(fd)) return 0;
    struct winsize w;
    if (ioctl(fd, TIOCGWINSZ, &w) == 0 && w.ws_col > 0) return w.ws_col;
    const char *env = getenv("COLUMNS");
    char *end;
    long c = env ? strtol(env, &end, 10) : 0;
    return env && *env && !*end && c > 0 && c < 10000 ? (int)c : 80;
}

/* Length of the line of the pieces whose drop rank is at most keep. */
static size_t joined_length(const gs_term_piece *piece, int n, int keep)
{
    size_t len = 0;
    for (int i = 0; i < n; i++)
        if (piece[i].drop <= keep) len += strlen(piece[i].text);
    return len;
}

char *gs_term_fit(char *out, size_t outsz, const gs_term_piece *piece, int n, int columns)
{
    int keep = 0;
    for (int i = 0; i < n; i++)
        if (piece[i].drop > keep) keep = piece[i].drop;
    while (columns > 0 && keep > 0 && joined_length(piece, n, keep) >= (size_t)columns) keep--;
    size_t len = 0;
    if (outsz) out[0] = '\0';
    for (int i = 0; i < n && len + 1 < outsz; i++)
        if (piece[i].drop <= keep) {
            size_t m = strlen(piece[i].text);
            if (m > outsz - 1 - len) m = outsz - 1 - len;
            memcpy(out + len, piece[i].text, m);
            len += m;
            out[len] = '\0';
        }
    if (columns > 0 && len >= (size_t)columns && (size_t)columns <= outsz) out[columns - 1] = '\0';
    return out;
}
