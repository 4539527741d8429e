/* test_fuzz.c: deterministic mutation fuzzing of every input format and of the command
 * lines of every tool through the real tools, and the reproducers of the crashes found so
 * far (tests/fuzz/).
 *
 * Each format has a valid base file; a seeded generator (gs_rng) derives mutated copies
 * (a number replaced by a hostile one, a byte flipped, a line deleted or doubled, garbage
 * inserted, the file cut short; binary files also get fields overwritten with extreme
 * values under recomputed checksums, so the mutation reaches the code past the checksum)
 * and each copy is given to the tools that read that format. Every run must end by
 * itself with exit status 0 (a clean run) or 1-2 (a clean error): a signal, a run over
 * the time limit (a hang) or a NaN / infinity in --json output is a failure, and its
 * file is kept in build/fuzz-failures/ with the command that failed.
 *
 *   build/tests/test_fuzz                      make test's size: a few mutants per tool
 *   build/tests/test_fuzz --runs N --seed S    N mutants per format and tool, 2N per command
 *                                              line (docs/reliability.md)
 *
 * Command lines (tests/fuzz/cmdlines.txt, and a valid one per tool mangled by the seeded
 * generator) run in a sandbox folder of copies of the files they read; they must give a
 * clean error with a message or a clean run. GAITSIM_FUZZ_VERBOSE=1 also prints the errors
 * whose message names none of the words a mutation changed.
 *
 * The outcome counts per format (clean error / clean run / signal / hang) are printed. */
#include "gaitsim/checkpoint.h"
#include "gaitsim/model.h"
#include "gaitsim/rng.h"
#include "gaitsim/storage.h"
#include "gaitsim/stream_msg.h"
#include "gs_test.h"

#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#define MODEL "models/planar18.osim"
#define POLICY "data/controllers/planar18_standard.ckpt"
/* A run longer than this is a hang: the longest clean one takes ~1 s, up to 45 s under the
 * sanitizers on a loaded machine, where the limit is three times longer. */
#define TIME_LIMIT_S 60.0

static int runs_per_tool = 4;
static uint64_t seed = 1;
static char dir[64];

enum { ERROR_EXIT, CLEAN_RUN, SIGNAL, HANG, BAD_JSON, NOUTCOME };
static const char *const outcome_names[NOUTCOME] = {"clean error", "clean run", "signal", "hang", "nan in JSON"};

/* ---- files ---- */

typedef struct {
    unsigned char *b;
    size_t n;
} bytes;

static bytes slurp(const char *path)
{
    bytes r = {0};
    FILE *f = fopen(path, "rb");
    if (!f) return r;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    r.b = malloc((size_t)n + 1);
    if (r.b && fread(r.b, 1, (size_t)n, f) == (size_t)n) r.n = (size_t)n;
    fclose(f);
    return r;
}

static int spit(const char *path, const bytes *d)
{
    FILE *f = fopen(path, "wb");
    if (!f) return -1;
    int ok = fwrite(d->b, 1, d->n, f) == d->n;
    return fclose(f) == 0 && ok ? 0 : -1;
}

/* d with bytes [at, at + len) replaced by `with` (wlen bytes). */
static void replace_bytes(bytes *d, size_t at, size_t len, const void *with, size_t wlen)
{
    unsigned char *o = malloc(d->n - len + wlen + 1);
    memcpy(o, d->b, at);
    memcpy(o + at, with, wlen);
    memcpy(o + at + wlen, d->b + at + len, d->n - at - len);
    free(d->b);
    d->b = o;
    d->n = d->n - len + wlen;
}

/* ---- mutations ---- */

static const char *const hostile[] = {
    "nan", "-nan", "NaN", "inf", "-inf", "Infinity", "1e308", "-1e308", "1e999", "1e-320", "0", "-0", "-1",
    "2147483648", "-2147483649", "9223372036854775808", "0x1p1023", "1e30", "-1e30", "", "abc", "1,5",
};
#define NHOSTILE (sizeof hostile / sizeof hostile[0])

static size_t pick(gs_rng *r, size_t n) { return n ? gs_rng_below(r, (uint32_t)(n > UINT32_MAX ? UINT32_MAX : n)) : 0; }

/* The start of a random number token of a text file (after a blank, '>' or '='), or n. */
static size_t find_number(gs_rng *r, const bytes *d, size_t *len)
{
    for (int tries = 0; tries < 200; tries++) {
        size_t at = pick(r, d->n);
        while (at < d->n && !(isdigit(d->b[at]) || d->b[at] == '-')) at++;
        if (at >= d->n) continue;
        unsigned char before = at ? d->b[at - 1] : ' ';
        if (!(isspace(before) || before == '>' || before == '=')) continue;
        size_t end = at;
        while (end < d->n && !isspace(d->b[end]) && d->b[end] != '<' && d->b[end] != ',') end++;
        *len = end - at;
        return at;
    }
    return d->n;
}

static size_t line_start(const bytes *d, size_t at)
{
    while (at > 0 && d->b[at - 1] != '\n') at--;
    return at;
}

static size_t line_end(const bytes *d, size_t at)
{
    while (at < d->n && d->b[at] != '\n') at++;
    return at < d->n ? at + 1 : at;
}

/* One mutation of a text file (.osim, .mot, .sto, config); its description into what. */
static void mutate_text(gs_rng *r, bytes *d, char *what, size_t wsz)
{
    unsigned kind = (unsigned)pick(r, 10);
    if (kind < 5) { /* most mutants: one number made hostile, the structure kept */
        size_t len, at = find_number(r, d, &len);
        if (at < d->n) {
            const char *h = hostile[pick(r, NHOSTILE)];
            snprintf(what, wsz, "number at byte %zu -> \"%s\"", at, h);
            replace_bytes(d, at, len, h, strlen(h));
            return;
        }
    }
    size_t at = pick(r, d->n);
    switch (kind) {
    case 5: {
        unsigned char c = (unsigned char)gs_rng_below(r, 256);
        snprintf(what, wsz, "byte %zu -> 0x%02x", at, c);
        if (d->n) d->b[at] = c;
        break;
    }
    case 6: {
        size_t s = line_start(d, at), e = line_end(d, at);
        snprintf(what, wsz, "line at byte %zu deleted", s);
        replace_bytes(d, s, e - s, "", 0);
        break;
    }
    case 7: {
        size_t s = line_start(d, at), e = line_end(d, at);
        snprintf(what, wsz, "line at byte %zu doubled", s);
        unsigned char *copy = malloc(e - s + 1);
        memcpy(copy, d->b + s, e - s);
        replace_bytes(d, s, 0, copy, e - s);
        free(copy);
        break;
    }
    case 8:
        snprintf(what, wsz, "garbage at byte %zu", at);
        replace_bytes(d, at, 0, "\t<x>\x01\xff 7e7 ]]>", 13);
        break;
    default:
        snprintf(what, wsz, "cut at byte %zu", at);
        d->n = at;
        break;
    }
}

static void put_be32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)(v >> 24); p[1] = (unsigned char)(v >> 16); p[2] = (unsigned char)(v >> 8); p[3] = (unsigned char)v;
}

static const uint32_t extreme32[] = {0, 1, 0x7fffffff, 0x80000000, 0xffffffff, 0xfffffffe, 0x10000, 0x7fc00000 /* NaN */,
                                     0x7f800000 /* inf */, 0xff800000 /* -inf */};
#define NEXTREME (sizeof extreme32 / sizeof extreme32[0])

/* One mutation of a binary file: a flipped byte, an extreme 32-bit value at a 4-byte
 * boundary, garbage inserted, or the file cut short. */
static void mutate_binary(gs_rng *r, bytes *d, size_t from, char *what, size_t wsz)
{
    unsigned kind = (unsigned)pick(r, 8);
    size_t span = d->n > from ? d->n - from : 1, at = from + pick(r, span);
    if (kind < 3 && d->n) {
        unsigned char x = (unsigned char)(1u << gs_rng_below(r, 8));
        snprintf(what, wsz, "byte %zu ^= 0x%02x", at, x);
        d->b[at < d->n ? at : d->n - 1] ^= x;
    } else if (kind < 6 && d->n >= 4) {
        at = (from + pick(r, span / 4) * 4);
        if (at + 4 > d->n) at = d->n - 4;
        uint32_t v = extreme32[pick(r, NEXTREME)];
        snprintf(what, wsz, "bytes %zu-%zu = 0x%08x", at, at + 3, v);
        if (gs_rng_below(r, 2)) put_be32(d->b + at, v); else memcpy(d->b + at, &v, 4);
    } else if (kind == 6) {
        snprintf(what, wsz, "garbage at byte %zu", at);
        replace_bytes(d, at < d->n ? at : d->n, 0, "\xed\xa1\xda\x01garbage", 11);
    } else {
        snprintf(what, wsz, "cut at byte %zu", at);
        if (at < d->n) d->n = at;
    }
}

/* Checkpoint mutants keep valid checksums half of the time (header of 32 bytes: CRC of
 * the payload at 24, of the first 28 bytes at 28; src/learn/checkpoint.c). */
static void mutate_checkpoint(gs_rng *r, bytes *d, char *what, size_t wsz)
{
    int resign = gs_rng_below(r, 2);
    mutate_binary(r, d, resign ? 32 : 0, what, wsz);
    if (!resign || d->n < 32) return;
    uint64_t plen;
    memcpy(&plen, d->b + 16, 8);
    if (plen > d->n - 32) return;
    uint32_t pcrc = gs_crc32(0, d->b + 32, (size_t)plen);
    memcpy(d->b + 24, &pcrc, 4);
    uint32_t hcrc = gs_crc32(0, d->b, 28);
    memcpy(d->b + 28, &hcrc, 4);
    size_t len = strlen(what);
    snprintf(what + len, wsz - len, " (checksums recomputed)");
}

/* ---- running a tool ---- */

/* JSON text with a bare word other than true, false and null (nan, inf, -nan) outside strings. */
static int json_has_non_number(const char *s)
{
    int in_string = 0;
    for (const char *p = s; *p; p++) {
        if (in_string) {
            if (*p == '\\' && p[1]) p++;
            else if (*p == '"') in_string = 0;
            continue;
        }
        if (*p == '"') { in_string = 1; continue; }
        if (isalpha((unsigned char)*p)) {
            const char *w = p;
            while (isalpha((unsigned char)*p)) p++;
            size_t n = (size_t)(p - w);
            int exponent = n == 1 && (*w == 'e' || *w == 'E') && w > s && isdigit((unsigned char)w[-1]);
            if (!exponent && !(n == 4 && !strncmp(w, "true", 4)) && !(n == 5 && !strncmp(w, "false", 5)) &&
                !(n == 4 && !strncmp(w, "null", 4)))
                return 1;
            p--;
        }
    }
    return 0;
}

/* Runs argv (NULL-terminated) in folder cwd (NULL: this one) with stdout to out_path and
 * stderr to err_path, under an address-space limit of 8 GiB (none under make
 * check-sanitize); the outcome. json 1: stdout is JSON; 2: it is when it is an object. */
static int run_tool_in(const char *cwd, char *const argv[], const char *out_path, const char *err_path, int json,
                       double *seconds)
{
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    pid_t pid = fork();
    if (pid == 0) {
        if (cwd && chdir(cwd) != 0) _exit(127);
        int o = open(out_path, O_WRONLY | O_CREAT | O_TRUNC, 0644), e = open(err_path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (o < 0 || e < 0) _exit(127);
        dup2(o, 1);
        dup2(e, 2);
        struct rlimit as = {8ull << 30, 8ull << 30};
        if (!getenv("ASAN_OPTIONS")) setrlimit(RLIMIT_AS, &as); /* AddressSanitizer reserves terabytes */
        execv(argv[0], argv);
        _exit(127);
    }
    int status = 0, outcome;
    for (;;) {
        pid_t w = waitpid(pid, &status, WNOHANG);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        *seconds = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
        if (w == pid) break;
        if (*seconds > (getenv("ASAN_OPTIONS") ? 3 : 1) * TIME_LIMIT_S) {
            kill(pid, SIGKILL);
            waitpid(pid, &status, 0);
            return HANG;
        }
        usleep(2000);
    }
    if (WIFSIGNALED(status)) return SIGNAL;
    int code = WEXITSTATUS(status);
    if (code == 127) return SIGNAL; /* could not start: counted as a failure */
    outcome = code == 0 ? CLEAN_RUN : code <= 2 ? ERROR_EXIT : SIGNAL;
    if (json && outcome == CLEAN_RUN) {
        bytes out = slurp(out_path);
        if (out.b) {
            out.b[out.n] = 0;
            const char *text = (const char *)out.b;
            int object = text[strspn(text, " \t\n")] == '{';
            if ((json == 1 || object) && json_has_non_number(text)) outcome = BAD_JSON;
        }
        free(out.b);
    }
    return outcome;
}

static int run_tool(char *const argv[], const char *out_path, const char *err_path, int json, double *seconds)
{
    return run_tool_in(NULL, argv, out_path, err_path, json, seconds);
}

/* ---- the formats and the tools that read them ---- */

typedef enum { TEXT, BINARY, CHECKPOINT } mutation_kind;

/* A tool command; "@IN" stands for the mutated file, "@OUT" for a fresh output path. */
typedef struct {
    const char *name;
    const char *argv[24];
    int json; /* stdout is JSON (checked for nan and inf) */
} tool_cmd;

typedef struct {
    const char *name, *ext;
    const char *base; /* the valid file mutants come from */
    mutation_kind kind;
    tool_cmd tools[4];
} format;

static long counts[8][NOUTCOME];
static double slowest;

/* argv of cmd with @IN and @OUT substituted; buffers in store. */
static void build_argv(const tool_cmd *cmd, const char *in, const char *out, char *argv[], char store[][512])
{
    int i = 0;
    for (; cmd->argv[i]; i++) {
        const char *a = cmd->argv[i];
        const char *at_in = strstr(a, "@IN"), *at_out = strstr(a, "@OUT");
        if (at_in) snprintf(store[i], 512, "%.*s%s%s", (int)(at_in - a), a, in, at_in + 3);
        else if (at_out) snprintf(store[i], 512, "%.*s%s%s", (int)(at_out - a), a, out, at_out + 4);
        else snprintf(store[i], 512, "%s", a);
        argv[i] = store[i];
    }
    argv[i] = NULL;
}

/* Keeps a failing input in build/fuzz-failures/ and prints how to reproduce it. */
static void keep_failure(const char *in, const char *ext, char *const argv[], int outcome, const char *what)
{
    static int kept;
    mkdir("build/fuzz-failures", 0755);
    char dst[256];
    snprintf(dst, sizeof dst, "build/fuzz-failures/%d%s", kept++, ext);
    bytes d = slurp(in);
    if (d.b) spit(dst, &d);
    free(d.b);
    printf("  %s (%s): kept as %s; command:", outcome_names[outcome], what, dst);
    for (int i = 0; argv[i]; i++) printf(" %s", argv[i]);
    printf("\n");
}

/* A new output path for each run: gaitsim-train refuses a folder that holds a run. */
static void fresh_out(char *out, size_t n)
{
    static long nrun;
    snprintf(out, n, "%s/out_%ld", dir, nrun++);
}

/* Runs every tool of format f on `in`; returns the number of failures. */
static int run_format_tools(int fi, const format *f, const char *in, const char *what)
{
    int failures = 0;
    for (int t = 0; t < 4 && f->tools[t].name; t++) {
        char store[24][512], *argv[24], out[128], stdout_path[128], stderr_path[128];
        fresh_out(out, sizeof out);
        snprintf(stdout_path, sizeof stdout_path, "%s/stdout", dir);
        snprintf(stderr_path, sizeof stderr_path, "%s/stderr", dir);
        build_argv(&f->tools[t], in, out, argv, store);
        double s;
        int o = run_tool(argv, stdout_path, stderr_path, f->tools[t].json, &s);
        if (s > slowest) slowest = s;
        counts[fi][o]++;
        if (o >= SIGNAL) {
            failures++;
            keep_failure(in, f->ext, argv, o, what);
        }
    }
    return failures;
}

static format formats[] = {
    {"osim", ".osim", MODEL, TEXT, {
        {"info", {"build/gaitsim-info", "@IN", "--json", NULL}, 1},
        {"sim", {"build/gaitsim-sim", "@IN", "--duration", "0.05", "--excitation", "0.1", "--json", NULL}, 1},
        {"eval", {"build/gaitsim-eval", "--model", "@IN", "--policy", "STD=" POLICY, "--scenario", "flat", "--trials",
                  "1", "--duration", "0.05", "--threads", "1", "--reference", "data/walk_planar18.mot", "--out",
                  "@OUT", NULL}, 0},
        {"train", {"build/gaitsim-train", "--model", "@IN", "--reference", "data/walk_planar18.mot", "--out", "@OUT",
                   "--envs", "2", "--steps-per-env", "4", "--updates", "1", NULL}, 0}}},
    {"mot", ".mot", "data/walk_planar18.mot", TEXT, {
        {"info", {"build/gaitsim-info", MODEL, "--pose", "@IN", "--time", "0.5", "--muscles", "--activation", "0.2",
                  "--json", NULL}, 1},
        {"sim", {"build/gaitsim-sim", MODEL, "--init", "@IN@0.2", "--duration", "0.05", "--json", NULL}, 1},
        {"eval", {"build/gaitsim-eval", "--model", MODEL, "--policy", "STD=" POLICY, "--scenario", "flat", "--trials",
                  "1", "--duration", "0.05", "--threads", "1", "--reference", "@IN", "--out", "@OUT", NULL}, 0}}},
    {"sto", ".sto", NULL /* written by make_excitation_sto */, TEXT, {
        {"sim", {"build/gaitsim-sim", MODEL, "--duration", "0.05", "--excitation", "@IN", "--json", NULL}, 1}}},
    {"checkpoint", ".ckpt", POLICY, CHECKPOINT, {
        {"eval", {"build/gaitsim-eval", "--model", MODEL, "--policy", "STD=@IN", "--scenario", "flat", "--trials", "1",
                  "--duration", "0.05", "--threads", "1", "--out", "@OUT", NULL}, 0}}},
    {"config", ".txt", NULL /* written by make_config */, TEXT, {
        {"train", {"build/gaitsim-train", "--env", "pendulum", "--config", "@IN", "--out", "@OUT", "--updates", "1",
                   "--envs", "4", "--steps-per-env", "8", NULL}, 0}}},
    {"lcm log", ".lcm", NULL /* written by make_log */, BINARY, {
        {"replay", {"build/gaitsim-monitor", "--replay", "@IN", "--to", "@OUT.mot", NULL}, 0},
        {"file://", {"build/gaitsim-monitor", "--lcm", "file://@IN?speed=0", "--plain", "--duration", "2", NULL}, 0}}},
};
#define NFORMAT (int)(sizeof formats / sizeof formats[0])

/* ---- base files the repository does not ship ---- */

/* Excitations of the model's 18 muscles, 0.1 to 0.3 over 0.2 s. */
static int make_excitation_sto(const char *path)
{
    char err[512];
    gs_model *m = gs_model_load(MODEL, NULL, err, sizeof err);
    if (!m) return -1;
    gs_table *t = gs_table_create(21, m->nmuscle);
    int rc = t ? 0 : -1;
    for (int c = 0; t && c < m->nmuscle; c++) rc |= gs_table_set_label(t, c, m->muscles[c].name);
    for (int i = 0; t && i < 21; i++) {
        t->time[i] = 0.01 * i;
        for (int c = 0; c < m->nmuscle; c++) t->values[(size_t)i * m->nmuscle + c] = 0.1 + 0.01 * ((i + c) % 21);
    }
    if (!rc) rc = gs_storage_write(path, t, 10, err, sizeof err);
    gs_table_free(t);
    gs_model_free(m);
    return rc;
}

/* The run settings a pendulum run writes (its config.txt). */
static int make_config(const char *path)
{
    char cmd[512];
    snprintf(cmd, sizeof cmd, "build/gaitsim-train --env pendulum --out %s/cfgrun --updates 1 --envs 4 "
             "--steps-per-env 8 > /dev/null 2>&1 && cp %s/cfgrun/config.txt %s", dir, dir, path);
    return system(cmd) == 0 ? 0 : -1;
}

/* A log of a model description and 20 states (what gaitsim-monitor --log records). */
static int make_log(const char *path)
{
    char err[512];
    gs_log *l = gs_log_open(path, err, sizeof err);
    if (!l) return -1;
    unsigned char buf[4096];
    char *names[3] = {"hip", "knee", "ankle"};
    int8_t rot[3] = {1, 1, 1};
    double none[1] = {0}, *rows[1] = {none};
    /* lcm-gen's encoders memcpy from every array, so empty ones still point somewhere */
    gaitsim_model_description md = {.model_name = "m", .model_path = "", .ncoord = 3, .coord_name = names,
                                    .coord_rotational = rot, .muscle_name = names, .body_name = names,
                                    .contact_name = names, .reward_name = names, .foot_name = names};
    int len = gaitsim_model_description_encode(buf, 0, sizeof buf, &md);
    gs_log_write(l, 1, "GAITSIM/MODEL", buf, len);
    for (int k = 0; k < 20; k++) {
        double q[3] = {0.01 * k, -0.02 * k, 0.03 * k};
        gaitsim_sim_state st = {.time = 0.01 * k, .env = 0, .episode = 0, .ncoord = 3, .q = q, .qdot = q,
                                .excitation = none, .activation = none, .fiber_length = none, .tendon_force = none,
                                .grf = rows, .cop = rows, .contact = rot};
        len = gaitsim_sim_state_encode(buf, 0, sizeof buf, &st);
        gs_log_write(l, 2 + k, "GAITSIM/SIM_STATE", buf, len);
    }
    return gs_log_close(l, err, sizeof err);
}

/* ---- the tests ---- */

static void fuzz_format(int fi)
{
    format *f = &formats[fi];
    bytes base = slurp(f->base);
    CHECK(base.b && base.n > 0, "%s: base file %s", f->name, f->base);
    if (!base.b) return;
    double s;
    char in[128], what[160] = "the base file";
    snprintf(in, sizeof in, "%s/in%s", dir, f->ext);
    spit(in, &base);
    /* The base file must run cleanly, or the mutants test nothing. */
    for (int t = 0; t < 4 && f->tools[t].name; t++) {
        char store[24][512], *argv[24], out[128], o_path[128], e_path[128];
        fresh_out(out, sizeof out);
        snprintf(o_path, sizeof o_path, "%s/stdout", dir);
        snprintf(e_path, sizeof e_path, "%s/stderr", dir);
        build_argv(&f->tools[t], in, out, argv, store);
        int o = run_tool(argv, o_path, e_path, f->tools[t].json, &s);
        bytes e = o == CLEAN_RUN ? (bytes){0} : slurp(e_path);
        if (e.b) e.b[e.n] = 0;
        CHECK(o == CLEAN_RUN, "%s: the base file gives \"%s\" with %s: %s", f->name, outcome_names[o], f->tools[t].name,
              e.b ? (const char *)e.b : "");
        free(e.b);
    }
    gs_rng r;
    gs_rng_seed(&r, seed, (uint64_t)fi);
    int failures = 0;
    for (int k = 0; k < runs_per_tool; k++) {
        bytes d = {malloc(base.n + 1), base.n};
        memcpy(d.b, base.b, base.n);
        int nmut = 1 + (int)gs_rng_below(&r, 2), len = 0;
        for (int j = 0; j < nmut; j++) {
            char one[128];
            if (f->kind == TEXT) mutate_text(&r, &d, one, sizeof one);
            else if (f->kind == CHECKPOINT) mutate_checkpoint(&r, &d, one, sizeof one);
            else mutate_binary(&r, &d, 0, one, sizeof one);
            len += snprintf(what + len, sizeof what - (size_t)len, "%s%s", j ? "; " : "", one);
            if (len >= (int)sizeof what) len = (int)sizeof what - 1;
        }
        spit(in, &d);
        free(d.b);
        failures += run_format_tools(fi, f, in, what);
    }
    free(base.b);
    long *c = counts[fi];
    printf("  %-10s %4ld runs: %ld clean error, %ld clean run, %ld signal, %ld hang, %ld nan in JSON\n", f->name,
           c[0] + c[1] + c[2] + c[3] + c[4], c[ERROR_EXIT], c[CLEAN_RUN], c[SIGNAL], c[HANG], c[BAD_JSON]);
    CHECK(failures == 0, "%s: %d mutant runs died by a signal, hung or printed nan in JSON", f->name, failures);
}

TEST(mutated_models_never_kill_a_tool) { fuzz_format(0); }
TEST(mutated_motions_never_kill_a_tool) { fuzz_format(1); }
TEST(mutated_excitation_files_never_kill_a_tool) { fuzz_format(2); }
TEST(mutated_checkpoints_never_kill_a_tool) { fuzz_format(3); }
TEST(mutated_configs_never_kill_a_tool) { fuzz_format(4); }
TEST(mutated_lcm_logs_never_kill_a_tool) { fuzz_format(5); }

/* tests/fuzz/regressions.txt: one crash found a line, as FORMAT|FROM|TO (the base file of
 * FORMAT with the first FROM replaced by TO; escapes \t \n), and the .lcm files in tests/fuzz/: logs
 * kept whole. Each must give a clean error or a clean run with every tool of its format. */
static int unescape(const char *s, char *out, size_t n)
{
    size_t k = 0;
    for (; *s && k + 1 < n; s++) {
        if (*s == '\\' && s[1] == 't') { out[k++] = '\t'; s++; }
        else if (*s == '\\' && s[1] == 'n') { out[k++] = '\n'; s++; }
        else out[k++] = *s;
    }
    out[k] = 0;
    return (int)k;
}

TEST(crashes_found_before_stay_fixed)
{
    FILE *list = fopen("tests/fuzz/regressions.txt", "r");
    CHECK(list != NULL, "tests/fuzz/regressions.txt");
    if (!list) return;
    char line[1024];
    int lineno = 0, cases = 0, failures = 0;
    while (fgets(line, sizeof line, list)) {
        lineno++;
        line[strcspn(line, "\n")] = 0;
        if (!line[0] || line[0] == '#') continue;
        char *from = strchr(line, '|'), *to = from ? strchr(from + 1, '|') : NULL;
        CHECK(from && to, "tests/fuzz/regressions.txt:%d: expected FORMAT|FROM|TO", lineno);
        if (!from || !to) continue;
        *from++ = 0;
        *to++ = 0;
        int fi = 0;
        while (fi < NFORMAT && strcmp(formats[fi].name, line)) fi++;
        CHECK(fi < NFORMAT, "tests/fuzz/regressions.txt:%d: unknown format \"%s\"", lineno, line);
        if (fi == NFORMAT) continue;
        char a[512], b[512];
        unescape(from, a, sizeof a);
        unescape(to, b, sizeof b);
        bytes d = slurp(formats[fi].base);
        unsigned char *at = d.b ? (unsigned char *)memmem(d.b, d.n, a, strlen(a)) : NULL;
        CHECK(at != NULL, "tests/fuzz/regressions.txt:%d: \"%s\" is not in %s", lineno, a, formats[fi].base);
        if (!at) { free(d.b); continue; }
        replace_bytes(&d, (size_t)(at - d.b), strlen(a), b, strlen(b));
        char in[128], what[64];
        snprintf(in, sizeof in, "%s/regression%s", dir, formats[fi].ext);
        snprintf(what, sizeof what, "tests/fuzz/regressions.txt:%d", lineno);
        spit(in, &d);
        free(d.b);
        failures += run_format_tools(fi, &formats[fi], in, what);
        cases++;
    }
    fclose(list);
    static const char *const logs[] = {"tests/fuzz/replay_data_length_2e31.lcm"};
    for (size_t i = 0; i < sizeof logs / sizeof logs[0]; i++) {
        CHECK(access(logs[i], R_OK) == 0, "%s", logs[i]);
        failures += run_format_tools(5, &formats[5], logs[i], logs[i]);
        cases++;
    }
    printf("  %d reproducers\n", cases);
    CHECK(cases >= 10 && failures == 0, "%d reproducers, %d failed", cases, failures);
}

/* ---- command lines ---- */

/* Bad command lines run in a sandbox: a folder of copies of every file they read, so that
 * whatever a mangled command line writes (an input taken for an output, say) stays in it.
 * Paths in the command lines below are relative to it; the tools run from it. */
static char box[96], root[4096];

static const struct { const char *from, *to; } box_files[] = {
    {MODEL, "planar18.osim"}, {"data/walk_planar18.mot", "walk.mot"}, {POLICY, "std.ckpt"},
    {"data/paper_slippery_survival.csv", "counts.csv"}, {"data/paper_uneven_survival.csv", "counts_uneven.csv"},
    {"results/planar18/flat/trials.csv", "flat/trials.csv"},
    {"results/planar18/slippery/trials.csv", "slippery/trials.csv"},
    {"results/planar18/uneven/trials.csv", "uneven/trials.csv"},
    {"data/opensim/subject_walk_armless_coordinates.mot", "ik.mot"},
    {"models/opensim/gait2392_thelen2003muscle.osim", "gait2392.osim"},
    {"models/opensim/gait10dof18musc.osim", "gait10dof18musc.osim"},
    {"../shared/opensim/rajagopal/Rajagopal2016.osim", "rajagopal.osim"},
    /* wrong files for any flag (copies: one taken for an output harms nothing) */
    {MODEL, "x.osim"}, {"data/walk_planar18.mot", "x.mot"}, {POLICY, "x.ckpt"}, {"data/paper_slippery_survival.csv", "x.csv"},
};

static int copy_file(const char *from, const char *to)
{
    bytes d = slurp(from);
    char path[256];
    snprintf(path, sizeof path, "%s/%s", box, to);
    int rc = d.b ? spit(path, &d) : -1;
    free(d.b);
    return rc;
}

/* 0 when the sandbox holds every file; it also has an empty file, a folder and the base
 * files test_fuzz writes (an excitation .sto, a config, an LCM log). */
static int make_box(void)
{
    static const char *const dirs[] = {"", "/flat", "/slippery", "/uneven", "/adir", "/models_out"};
    char path[256];
    for (size_t i = 0; i < sizeof dirs / sizeof dirs[0]; i++) {
        snprintf(path, sizeof path, "%s%s", box, dirs[i]);
        if (mkdir(path, 0755) && errno != EEXIST) return -1;
    }
    int rc = 0;
    for (size_t i = 0; i < sizeof box_files / sizeof box_files[0]; i++) rc |= copy_file(box_files[i].from, box_files[i].to);
    rc |= copy_file(formats[2].base, "exc.sto") | copy_file(formats[4].base, "config.txt") |
          copy_file(formats[5].base, "log.lcm") | copy_file(formats[5].base, "x.lcm");
    snprintf(path, sizeof path, "%s/empty", box);
    rc |= spit(path, &(bytes){(unsigned char *)"", 0});
    return rc;
}

/* A command line: its words, "@OUT" for a new output path in the sandbox, "@LONG" for a
 * 5000-character word. The first word is the tool (gaitsim-NAME without the prefix). */
#define MAX_WORDS 48
typedef struct {
    int n;
    const char *w[MAX_WORDS];
} cmdline;

static char long_word[5001];

/* Runs c; the outcome, with stderr's text in err (its first errsz - 1 bytes). */
static int run_cmdline(const cmdline *c, char *err, size_t errsz)
{
    char store[MAX_WORDS][512], *argv[MAX_WORDS + 1], o_path[128], e_path[128];
    int json = 0;
    for (int i = 0; i < c->n; i++) {
        const char *w = c->w[i];
        if (i == 0) snprintf(store[i], sizeof store[i], "%.400s/build/gaitsim-%s", root, w);
        else if (!strcmp(w, "@OUT")) {
            static long nout;
            snprintf(store[i], sizeof store[i], "out_%ld", nout++);
        } else snprintf(store[i], sizeof store[i], "%s", w);
        argv[i] = !strcmp(w, "@LONG") ? long_word : store[i];
        json |= !strcmp(w, "--json");
    }
    argv[c->n] = NULL;
    snprintf(o_path, sizeof o_path, "%s/stdout", dir);
    snprintf(e_path, sizeof e_path, "%s/stderr", dir);
    double s;
    int o = run_tool_in(box, argv, o_path, e_path, json ? 2 : 0, &s);
    if (s > slowest) slowest = s;
    bytes e = slurp(e_path);
    snprintf(err, errsz, "%.*s", e.b ? (int)(e.n < errsz ? e.n : errsz - 1) : 0, e.b ? (const char *)e.b : "");
    free(e.b);
    return o;
}

static void print_cmdline(const cmdline *c)
{
    printf("   ");
    for (int i = 0; i < c->n; i++) printf(" %s", !*c->w[i] ? "''" : !strcmp(c->w[i], "@LONG") ? "@LONG" : c->w[i]);
    printf("\n");
}

static long cmd_counts[NOUTCOME];

/* tests/fuzz/cmdlines.txt: one bad command line a line, "EXPECT|TOOL WORD ...", words
 * split at spaces ('' an empty word). EXPECT "run": exit status 0; "error:TEXT": a clean
 * error (status 1 or 2) whose message holds TEXT. */
TEST(bad_command_lines_give_clean_errors)
{
    FILE *list = fopen("tests/fuzz/cmdlines.txt", "r");
    CHECK(list != NULL, "tests/fuzz/cmdlines.txt");
    if (!list) return;
    char line[1024], err[8192];
    int lineno = 0, cases = 0;
    while (fgets(line, sizeof line, list)) {
        lineno++;
        line[strcspn(line, "\n")] = 0;
        if (!line[0] || line[0] == '#') continue;
        char *bar = strchr(line, '|');
        CHECK(bar && (!strncmp(line, "run|", 4) || !strncmp(line, "error:", 6)),
              "tests/fuzz/cmdlines.txt:%d: expected run|... or error:TEXT|...", lineno);
        if (!bar) continue;
        *bar = 0;
        cmdline c = {0};
        for (char *w = strtok(bar + 1, " "); w && c.n < MAX_WORDS; w = strtok(NULL, " ")) c.w[c.n++] = strcmp(w, "''") ? w : "";
        int o = run_cmdline(&c, err, sizeof err);
        cmd_counts[o]++;
        cases++;
        const char *want = line[0] == 'e' ? line + 6 : NULL;
        int ok = want ? o == ERROR_EXIT && strstr(err, want) : o == CLEAN_RUN;
        CHECK(ok, "tests/fuzz/cmdlines.txt:%d: expected %s%s, got \"%s\": %.400s", lineno,
              want ? "a clean error naming " : "a clean run", want ? want : "", outcome_names[o], err);
        if (!ok) print_cmdline(&c);
    }
    fclose(list);
    printf("  %d bad command lines: %ld clean error, %ld clean run, %ld signal, %ld hang, %ld nan in JSON\n", cases,
           cmd_counts[ERROR_EXIT], cmd_counts[CLEAN_RUN], cmd_counts[SIGNAL], cmd_counts[HANG], cmd_counts[BAD_JSON]);
    CHECK(cases >= 100, "%d command lines", cases);
}

/* Valid command lines of every tool (each must run cleanly) and the flags each knows:
 * the generator mangles the first with the second and with hostile words. */
typedef struct {
    const char *words[MAX_WORDS];
    const char *flags[40];
} tool_line;

static const tool_line tool_lines[] = {
    {{"info", "planar18.osim", "--pose", "walk.mot", "--time", "0.5", "--muscles", "--activation", "0.2", "--scale", "1.8",
      "75", "--json", NULL},
     {"--json", "--muscles", "--pose", "--time", "--activation", "--scale", "--help", NULL}},
    {{"sim", "planar18.osim", "--init", "walk.mot@0.2", "--duration", "0.05", "--dt", "0.001", "--terrain", "slippery:0.3",
      "--seed", "3", "--excitation", "exc.sto", "--out", "@OUT", "--out-states", "@OUT", "--json", NULL},
     {"--duration", "--dt", "--terrain", "--seed", "--init", "--fix-pelvis", "--out", "--json", "--excitation",
      "--pd-target", "--out-states", "--millard-as-thelen", "--lcm", "--lcm-hz", "--lcm-prefix", "--lcm-required", NULL}},
    {{"eval", "--model", "planar18.osim", "--policy", "STD=std.ckpt", "--scenario", "slippery", "--friction", "0.3",
      "--trials", "1", "--duration", "0.05", "--seed", "1", "--threads", "1", "--reference", "walk.mot", "--emg", "",
      "--stiffness-every", "2", "--record", "STD:0.3:0", "--out", "@OUT", NULL},
     {"--stats", "--alpha", "--model", "--reference", "--policy", "--scenario", "--friction", "--height-scale",
      "--trials", "--duration", "--seed", "--threads", "--out", "--record", "--emg", "--stiffness-every",
      "--rank-timeout", "--json", "--clipped-mean", "--lcm", "--lcm-required", NULL}},
    {{"eval", "--stats", "counts.csv", "--alpha", "0.05", "--json", NULL},
     {"--stats", "--alpha", "--json", "--trials", "--model", NULL}},
    {{"train", "--model", "planar18.osim", "--reference", "walk.mot", "--out", "@OUT", "--envs", "2", "--steps-per-env",
      "4", "--updates", "1", "--seed", "2", "--threads", "1", "--objective", "ACT", "--checkpoint-every", "1", NULL},
     {"--model", "--out", "--reference", "--objective", "--init", "--envs", "--steps-per-env", "--updates", "--threads",
      "--seed", "--config", "--checkpoint-every", "--stiffness-unit", "--weights", "--stiffness-target", "--resume",
      "--env", "--rank-timeout", "--lr", "--hidden", "--epochs", "--lcm", NULL}},
    {{"train", "--env", "pendulum", "--config", "config.txt", "--out", "@OUT", "--updates", "1", "--envs", "4",
      "--steps-per-env", "8", NULL},
     {"--env", "--config", "--out", "--updates", "--envs", "--steps-per-env", "--init", "--resume", "--model", NULL}},
    {{"monitor", "--replay", "log.lcm", "--to", "@OUT", "--prefix", "GAITSIM", "--env", "0", "--episode", "0", NULL},
     {"--lcm", "--prefix", "--log", "--plain", "--duration", "--until-end", "--replay", "--to", "--env", "--episode",
      NULL}},
    {{"monitor", "--lcm", "file://log.lcm?speed=0", "--plain", "--duration", "2", "--log", "@OUT", NULL},
     {"--lcm", "--prefix", "--log", "--plain", "--duration", "--until-end", "--replay", "--to", NULL}},
    {{"report", "--flat", "flat", "--slippery", "slippery", "--uneven", "uneven", "--paper-slippery", "counts.csv",
      "--paper-uneven", "counts_uneven.csv", "--alpha", "0.05", "--out", "@OUT", NULL},
     {"--flat", "--slippery", "--uneven", "--paper-slippery", "--paper-uneven", "--alpha", "--out", NULL}},
    {{"build-models", "--rajagopal", "rajagopal.osim", "--gait2392", "gait2392.osim", "--planar", "gait10dof18musc.osim",
      "--out-dir", "models_out", NULL},
     {"--rajagopal", "--gait2392", "--planar", "--out-dir", NULL}},
    {{"make-reference", "ik.mot", "0.248", "1.3925", "planar18", "@OUT", "--ground", "planar18.osim", NULL},
     {"--ground", NULL}},
};
#define NTOOL_LINE (int)(sizeof tool_lines / sizeof tool_lines[0])

/* Words a value may be replaced by: hostile numbers, malformed specifications and files
 * that are missing, empty, a folder, of another format or under a file. */
static const char *const hostile_words[] = {
    "nan", "-nan", "inf", "-inf", "1e308", "-1e308", "1e999", "1e-320", "0", "-0", "-1", "1", "2147483648",
    "-2147483649", "4294967296", "9223372036854775808", "0x1p1023", "1e30", "1,5", "", " ", "abc", "1e", "+", "0.5x",
    ":", "=", "@", ",,,", "-", "--", "STD=", "=x", "x:y:z", "slippery:", "uneven:1e308", "file://missing.lcm",
    "bogus://x", "@LONG", "missing.osim", "missing/dir/x", "x.osim", "x.mot", "x.ckpt", "x.lcm", "x.csv", "empty",
    "adir", "x.osim/sub", "walk.mot@99", "walk.mot@nan", "walk.mot@", "STD:9:9",
};
#define NHOSTILE_WORDS (sizeof hostile_words / sizeof hostile_words[0])

static const char *const junk_words[] = {"--bogus", "-", "--", "-x", "---", "--json=1", "--duration=1", "", " ", "-h"};

static int is_flag(const char *w) { return w[0] == '-' && w[1] == '-' && w[2]; }

/* One mutation of c (a value replaced, a word deleted, a flag inserted with or without a
 * value, a flag given twice, a flag replaced by another, junk inserted). The words it
 * touched go into culprit[] (a clean error should name one of them). */
static void mutate_cmdline(gs_rng *r, cmdline *c, const tool_line *t, const char **culprit, int *nculprit)
{
    int nflags = 0;
    while (t->flags[nflags]) nflags++;
    const char *hostile_word = hostile_words[pick(r, NHOSTILE_WORDS)];
    const char *flag = t->flags[pick(r, (size_t)nflags)];
    unsigned kind = (unsigned)pick(r, 6);
    int at = 1 + (int)pick(r, (size_t)(c->n - 1 > 0 ? c->n - 1 : 1));
    if (kind == 0 || kind == 1) { /* a value (a word that is not a flag) made hostile */
        for (int tries = 0; tries < 20 && at < c->n && is_flag(c->w[at]); tries++) at = 1 + (int)pick(r, (size_t)c->n - 1);
        if (at < c->n && !is_flag(c->w[at])) {
            culprit[(*nculprit)++] = c->w[at - 1];
            c->w[at] = hostile_word;
            culprit[(*nculprit)++] = hostile_word;
            return;
        }
    }
    if (kind == 2 && c->n > 1 && at < c->n) { /* a word deleted */
        culprit[(*nculprit)++] = c->w[at];
        if (at > 1) culprit[(*nculprit)++] = c->w[at - 1];
        if (at + 1 < c->n) culprit[(*nculprit)++] = c->w[at + 1];
        memmove(&c->w[at], &c->w[at + 1], (size_t)(c->n - at - 1) * sizeof c->w[0]);
        c->n--;
        return;
    }
    if (kind == 3 && at < c->n && is_flag(c->w[at])) { /* a flag replaced by another */
        culprit[(*nculprit)++] = c->w[at];
        c->w[at] = flag;
        culprit[(*nculprit)++] = flag;
        if (at + 1 < c->n) culprit[(*nculprit)++] = c->w[at + 1];
        return;
    }
    if (c->n + 2 > MAX_WORDS) return;
    if (kind == 4) { /* junk inserted */
        const char *j = junk_words[pick(r, sizeof junk_words / sizeof junk_words[0])];
        memmove(&c->w[at + 1], &c->w[at], (size_t)(c->n - at) * sizeof c->w[0]);
        c->w[at] = j;
        c->n++;
        culprit[(*nculprit)++] = j;
        if (at + 1 < c->n) culprit[(*nculprit)++] = c->w[at + 1];
        culprit[(*nculprit)++] = c->w[at - 1];
        return;
    }
    /* a flag of the tool inserted, given twice or at the end without its value */
    int with_value = gs_rng_below(r, 3) != 0;
    if (gs_rng_below(r, 2)) at = c->n;
    memmove(&c->w[at + 1 + with_value], &c->w[at], (size_t)(c->n - at) * sizeof c->w[0]);
    c->w[at] = flag;
    if (with_value) c->w[at + 1] = hostile_word;
    c->n += 1 + with_value;
    culprit[(*nculprit)++] = flag;
    culprit[(*nculprit)++] = c->w[at - 1];
    if (with_value) culprit[(*nculprit)++] = hostile_word;
    if (at + 1 + with_value < c->n) culprit[(*nculprit)++] = c->w[at + 1 + with_value];
}

/* Whether the message names one of the culprit words (flags also without their dashes,
 * as gaitsim-train's settings do; the empty word as "" or '' or an empty string). */
static int names_culprit(const char *err, const char *const *culprit, int n)
{
    for (int i = 0; i < n; i++) {
        const char *w = culprit[i];
        if (!strcmp(w, "@LONG")) w = "aaaaaaaaaa";
        if (!*w || !strcmp(w, " ")) {
            if (strstr(err, "\"\"") || strstr(err, "''") || strstr(err, "empty") || strstr(err, "\" \"") || strstr(err, "' '")) return 1;
            continue;
        }
        if (strstr(err, w)) return 1;
        if (is_flag(w) && strlen(w) > 3 && strstr(err, w + 2)) return 1;
        if (!strncmp(w, "@OUT", 4) && strstr(err, "out_")) return 1;
    }
    return 0;
}

TEST(mangled_command_lines_give_clean_errors)
{
    char err[8192];
    long fails = 0, unnamed = 0, runs = 0;
    long before[NOUTCOME];
    memcpy(before, cmd_counts, sizeof before);
    for (int t = 0; t < NTOOL_LINE; t++) {
        cmdline base = {0};
        while (tool_lines[t].words[base.n]) { base.w[base.n] = tool_lines[t].words[base.n]; base.n++; }
        int o = run_cmdline(&base, err, sizeof err);
        CHECK(o == CLEAN_RUN, "the valid command line of gaitsim-%s gives \"%s\": %.400s", base.w[0], outcome_names[o], err);
        if (o != CLEAN_RUN) print_cmdline(&base);
        gs_rng r;
        gs_rng_seed(&r, seed, 100 + (uint64_t)t);
        for (int k = 0; k < runs_per_tool * 2; k++) {
            cmdline c = base;
            const char *culprit[16];
            int nculprit = 0, nmut = 1 + (int)gs_rng_below(&r, 2);
            for (int j = 0; j < nmut; j++) mutate_cmdline(&r, &c, &tool_lines[t], culprit, &nculprit);
            o = run_cmdline(&c, err, sizeof err);
            cmd_counts[o]++;
            runs++;
            int bad = o >= SIGNAL || (o == ERROR_EXIT && !err[0]);
            int named = o != ERROR_EXIT || names_culprit(err, culprit, nculprit);
            if (bad) fails++;
            if (!named) unnamed++;
            if (bad || (!named && getenv("GAITSIM_FUZZ_VERBOSE"))) {
                printf("  %s%s: %.300s\n", outcome_names[o], named ? "" : " (the message names none of the words changed)", err);
                print_cmdline(&c);
            }
        }
    }
    printf("  %ld mangled command lines: %ld clean error (%ld naming none of the words changed), %ld clean run, %ld signal, "
           "%ld hang, %ld nan in JSON\n", runs, cmd_counts[ERROR_EXIT] - before[ERROR_EXIT], unnamed,
           cmd_counts[CLEAN_RUN] - before[CLEAN_RUN], cmd_counts[SIGNAL] - before[SIGNAL], cmd_counts[HANG] - before[HANG],
           cmd_counts[BAD_JSON] - before[BAD_JSON]);
    CHECK(fails == 0, "%ld command lines died by a signal, hung, printed nan in JSON or failed without a message", fails);
}

int main(int argc, char **argv)
{
    for (int i = 1; i + 1 < argc; i += 2) {
        if (!strcmp(argv[i], "--runs")) runs_per_tool = atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--seed")) seed = strtoull(argv[i + 1], NULL, 10);
    }
    snprintf(dir, sizeof dir, "/tmp/gaitsim-fuzz-%d", (int)getpid());
    mkdir(dir, 0755);
    static char sto[128], cfg[128], log[128];
    snprintf(sto, sizeof sto, "%s/base.sto", dir);
    snprintf(cfg, sizeof cfg, "%s/base.txt", dir);
    snprintf(log, sizeof log, "%s/base.lcm", dir);
    formats[2].base = make_excitation_sto(sto) == 0 ? sto : "";
    formats[4].base = make_config(cfg) == 0 ? cfg : "";
    formats[5].base = make_log(log) == 0 ? log : "";
    snprintf(box, sizeof box, "%s/box", dir);
    memset(long_word, 'a', sizeof long_word - 1);
    if (!getcwd(root, sizeof root) || make_box()) printf("  could not fill the sandbox %s\n", box);
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    printf("  seed %llu, %d mutants per format and tool\n", (unsigned long long)seed, runs_per_tool);
    RUN(mutated_models_never_kill_a_tool);
    RUN(mutated_motions_never_kill_a_tool);
    RUN(mutated_excitation_files_never_kill_a_tool);
    RUN(mutated_checkpoints_never_kill_a_tool);
    RUN(mutated_configs_never_kill_a_tool);
    RUN(mutated_lcm_logs_never_kill_a_tool);
    RUN(crashes_found_before_stay_fixed);
    RUN(bad_command_lines_give_clean_errors);
    RUN(mangled_command_lines_give_clean_errors);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("  %.1f s in all, the slowest run %.2f s\n",
           (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec), slowest);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0) printf("  could not remove %s\n", dir);
    return TEST_SUMMARY();
}
