/* test_eval_output.c: gaitsim-eval writes exactly the bytes it wrote when the expected
 * files were made. Five fixed-seed runs on planar18 with two shipped controllers (flat,
 * slippery with --record, uneven on two threads, --stats as text and as JSON): stdout,
 * the deterministic lines of stderr (not the progress bar nor the wall time), trials.csv,
 * summary.json, the figures and the recorded trial, each compared by SHA-256 against
 * tests/expected/eval_output/<case>.sha256, and no file more or less.
 *
 * The manifests hold what the default build (-O2, gcc, x86-64) writes; regenerate them
 * with GS_EVAL_OUTPUT_UPDATE=1 build/tests/test_eval_output, only for a change meant to
 * alter the output. Run from the repository root after building build/gaitsim-eval
 * (GS_EVAL_TOOL=path: another build's, e.g. build-portable/gaitsim-eval; same bytes). */
#include "gs_test.h"

#include <dirent.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#define TOOL (getenv("GS_EVAL_TOOL") ? getenv("GS_EVAL_TOOL") : "build/gaitsim-eval")
#define TMP "build/tests/eval_output"
#define EXPECTED "tests/expected/eval_output"
#define PLANAR "--model models/planar18.osim --policy STD=data/controllers/planar18_standard.ckpt " \
               "--policy ACT=data/controllers/planar18_ACT.ckpt --trials 2 --duration 2 "

static const struct {
    const char *name, *args; /* args: DIR stands for the case's output folder */
} cases[] = {
    {"flat", PLANAR "--scenario flat --seed 3 --out DIR"},
    {"slippery", PLANAR "--scenario slippery --friction 0.2,0.3 --seed 5 --record ACT:0.30:1 --out DIR"},
    {"uneven", PLANAR "--scenario uneven --height-scale 0.02,0.04 --seed 7 --threads 2 --stiffness-every 2 --out DIR"},
    {"stats_text", "--stats data/paper_slippery_survival.csv"},
    {"stats_json", "--stats data/paper_uneven_survival.csv --json --alpha 0.01"},
};

static int exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

/* The stderr lines that do not change from run to run: the progress bar (redrawn with
 * carriage returns) and the timing line go. */
static int keep_deterministic_lines(const char *in, const char *out)
{
    FILE *f = fopen(in, "r"), *g = fopen(out, "w");
    char *line = NULL;
    size_t cap = 0;
    while (f && g && getline(&line, &cap, f) >= 0)
        if (!strchr(line, '\r') && !strstr(line, " s wall (")) fputs(line, g);
    free(line);
    int rc = f && g ? 0 : -1;
    if (f) fclose(f);
    if (g && fclose(g)) rc = -1;
    return rc;
}

static int by_name(const void *a, const void *b) { return strcmp(*(char *const *)a, *(char *const *)b); }

/* 1 when folder dir holds exactly the files the manifest lists ("hash  name" lines). */
static int same_names(const char *dir, const char *manifest)
{
    char *listed[64], *found[64], line[512];
    int nl = 0, nf = 0, same = 1;
    FILE *f = fopen(manifest, "r");
    while (f && nl < 64 && fgets(line, sizeof line, f)) {
        line[strcspn(line, "\n")] = 0;
        if (strlen(line) > 66) listed[nl++] = strdup(line + 66);
    }
    if (f) fclose(f);
    DIR *d = opendir(dir);
    for (struct dirent *e; d && nf < 64 && (e = readdir(d));)
        if (e->d_name[0] != '.') found[nf++] = strdup(e->d_name);
    if (d) closedir(d);
    qsort(listed, (size_t)nl, sizeof *listed, by_name);
    qsort(found, (size_t)nf, sizeof *found, by_name);
    same = f && d && nl == nf;
    for (int i = 0; same && i < nl; i++) same = listed[i] && found[i] && strcmp(listed[i], found[i]) == 0;
    for (int i = 0; !same && i < nf; i++) printf("  written: %s\n", found[i]);
    for (int i = 0; i < nl; i++) free(listed[i]);
    for (int i = 0; i < nf; i++) free(found[i]);
    return same;
}

/* Runs case k into TMP/<name>/ (stdout and stderr beside the tool's files); its status. */
static int run_case(int k, char *dir, size_t n)
{
    char args[1024], cmd[2048];
    snprintf(dir, n, TMP "/%s", cases[k].name);
    snprintf(cmd, sizeof cmd, "rm -rf %s && mkdir -p %s", dir, dir);
    if (system(cmd) != 0) return -1;
    const char *at = strstr(cases[k].args, "DIR");
    if (at) snprintf(args, sizeof args, "%.*s%s%s", (int)(at - cases[k].args), cases[k].args, dir, at + 3);
    else snprintf(args, sizeof args, "%s", cases[k].args);
    snprintf(cmd, sizeof cmd, "%s %s > %s/stdout 2> " TMP "/%s.stderr", TOOL, args, dir, cases[k].name);
    int st = system(cmd);
    char raw[512], kept[512];
    snprintf(raw, sizeof raw, TMP "/%s.stderr", cases[k].name);
    snprintf(kept, sizeof kept, "%s/stderr", dir);
    if (keep_deterministic_lines(raw, kept)) return -1;
    return st;
}

TEST(eval_output_is_unchanged)
{
    if (!exists(TOOL)) {
        CHECK(0, "%s is not built", TOOL);
        return;
    }
    int update = getenv("GS_EVAL_OUTPUT_UPDATE") != NULL;
    char root[4096];
    if (!getcwd(root, sizeof root)) {
        CHECK(0, "getcwd");
        return;
    }
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        char dir[256], manifest[256], cmd[8192];
        int st = run_case((int)k, dir, sizeof dir);
        CHECK(st == 0, "%s: gaitsim-eval status %d (see %s)", cases[k].name, st, dir);
        if (st) continue;
        snprintf(manifest, sizeof manifest, EXPECTED "/%s.sha256", cases[k].name);
        if (update) {
            snprintf(cmd, sizeof cmd, "mkdir -p " EXPECTED " && (cd %s && LC_ALL=C ls | xargs sha256sum) > %s", dir,
                     manifest);
            CHECK(system(cmd) == 0, "%s: cannot write %s", cases[k].name, manifest);
            printf("  wrote %s\n", manifest);
            continue;
        }
        if (!exists(manifest)) {
            CHECK(0, "%s is missing", manifest);
            continue;
        }
        CHECK(same_names(dir, manifest), "%s: the files written are not those listed in %s", cases[k].name, manifest);
        snprintf(cmd, sizeof cmd, "cd %s && sha256sum --quiet -c %s/%s", dir, root, manifest);
        CHECK(system(cmd) == 0, "%s: output differs from %s (the run is in %s)", cases[k].name, manifest, dir);
    }
}

int main(void)
{
    RUN(eval_output_is_unchanged);
    return TEST_SUMMARY();
}
