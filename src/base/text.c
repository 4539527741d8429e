/* text.c: gaitsim/text.h. */
#include "gaitsim/text.h"

#include <ctype.h>
#include <string.h>

char *gs_text_trim(char *s)
{
    while (isspace((unsigned char)*s)) s++;
    char *e = s + strlen(s);
    while (e > s && isspace((unsigned char)e[-1])) *--e = '\0';
    return s;
}

int gs_text_skippable(const char *line)
{
    while (isspace((unsigned char)*line)) line++;
    return *line == '\0' || *line == '#';
}

int gs_text_valid_utf8(const char *s)
{
    for (const unsigned char *c = (const unsigned char *)s; *c;) {
        int extra = *c < 0x80 ? 0 : (*c & 0xE0) == 0xC0 ? 1 : (*c & 0xF0) == 0xE0 ? 2 : (*c & 0xF8) == 0xF0 ? 3 : -1;
        if (extra < 0) return 0;
        c++;
        for (int k = 0; k < extra; k++, c++)
            if ((*c & 0xC0) != 0x80) return 0;
    }
    return 1;
}

int gs_csv_count_fields(const char *line)
{
    int n = 1;
    for (; *line; line++) n += *line == ',';
    return n;
}

void gs_csv_split(char *line, char **field)
{
    int n = 0;
    for (char *s = line;;) {
        char *comma = strchr(s, ',');
        if (comma) *comma = '\0';
        field[n++] = gs_text_trim(s);
        if (!comma) return;
        s = comma + 1;
    }
}
