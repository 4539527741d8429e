/* test_info.c: gaitsim-info end to end against OpenSim 4.6: at each oracle pose, written
 * as a .mot (radians), the tool's JSON body origins, muscle-tendon lengths, moment arms and
 * equilibrium tendon forces (--activation) agree with tests/oracle/; and bad input fails
 * with a message. */
#include "gaitsim/json.h"
#include "gs_test.h"
#include "oracle_csv.h"

#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define TOOL "build/gaitsim-info"
#define MODEL "models/opensim/gait2392_thelen2003muscle.osim"

static char *run(const char *cmd, int *status)
{
    FILE *p = popen(cmd, "r");
    if (!p) return NULL;
    size_t cap = 1 << 20, n = 0;
    char *out = malloc(cap);
    size_t got;
    while ((got = fread(out + n, 1, cap - n - 1, p)) > 0) {
        n += got;
        if (n + 1 >= cap) out = realloc(out, cap *= 2);
    }
    out[n] = 0;
    *status = pclose(p);
    return out;
}

/* The number after "key": inside the JSON object that starts at the first occurrence of
 * "name": "<name>" (or anywhere when name is NULL). NAN when absent. */
static double json_number(const char *json, const char *name, const char *key)
{
    const char *at = json;
    if (name) {
        char pat[160];
        snprintf(pat, sizeof pat, "\"name\": \"%s\"", name);
        at = strstr(json, pat);
        if (!at) return NAN;
    }
    char pat[160];
    snprintf(pat, sizeof pat, "\"%s\": ", key);
    const char *k = strstr(at, pat);
    return k ? atof(k + strlen(pat)) : NAN;
}

static double json_vec(const char *json, const char *name, const char *key, int i)
{
    char pat[160];
    snprintf(pat, sizeof pat, "\"name\": \"%s\"", name);
    const char *at = strstr(json, pat);
    if (!at) return NAN;
    snprintf(pat, sizeof pat, "\"%s\": [", key);
    const char *k = strstr(at, pat);
    if (!k) return NAN;
    k += strlen(pat);
    for (int j = 0; j < i; j++) k = strchr(k, ',') + 1;
    return atof(k);
}

TEST(info_at_oracle_poses_matches_opensim)
{
    if (access(TOOL, X_OK) != 0) { CHECK(0, "%s not built", TOOL); return; }
    csv_table *poses = csv_read("tests/oracle/gait2392_public_poses.csv");
    csv_table *bodies = csv_read("tests/oracle/gait2392_public_bodies.csv");
    csv_table *mus = csv_read("tests/oracle/gait2392_public_muscles.csv");
    CHECK(poses && bodies && mus, "oracle tables");
    if (!poses || !bodies || !mus) return;
    double worst_body = 0, worst_len = 0, worst_r = 0, worst_force = 0;
    int forces = 0;
    for (int p = 0; p < poses->nrow; p++) {
        char mot[256], cmd[700];
        snprintf(mot, sizeof mot, "/tmp/gaitsim_info_%d_pose%d.mot", (int)getpid(), p);
        FILE *f = fopen(mot, "w");
        fprintf(f, "pose\nversion=1\nnRows=1\nnColumns=%d\ninDegrees=no\nendheader\ntime", poses->ncol - 1);
        for (int c = 2; c < poses->ncol; c++) fprintf(f, "\t%s", poses->head[c]);
        fprintf(f, "\n0");
        for (int c = 2; c < poses->ncol; c++) fprintf(f, "\t%s", poses->cell[p][c]);
        fprintf(f, "\n");
        fclose(f);
        double a = csv_num(poses, p, 1);
        snprintf(cmd, sizeof cmd, "%s %s --pose %s --muscles --activation %.17g --json", TOOL, MODEL, mot, a);
        int st;
        char *out = run(cmd, &st);
        CHECK(out && st == 0, "pose %d: %s", p, cmd);
        if (!out || st) { free(out); continue; }
        for (int r = 0; r < bodies->nrow; r++) {
            if (atoi(bodies->cell[r][0]) != p) continue;
            for (int i = 0; i < 3; i++)
                worst_body = fmax(worst_body, fabs(json_vec(out, bodies->cell[r][1], "origin", i) - csv_num(bodies, r, 2 + i)));
        }
        int cl = csv_col(mus, "mtu_length"), cf = csv_col(mus, "tendon_force_at_activation"),
            cm = csv_col(mus, "at_min_fiber_length"), ck = csv_col(mus, "r_knee_angle_r");
        for (int r = 0; r < mus->nrow; r++) {
            if (atoi(mus->cell[r][0]) != p) continue;
            const char *name = mus->cell[r][1];
            worst_len = fmax(worst_len, fabs(json_number(out, name, "mtu_length") - csv_num(mus, r, cl)));
            worst_r = fmax(worst_r, fabs(json_number(out, name, "knee_angle_r") - csv_num(mus, r, ck)));
            if (csv_num(mus, r, cm) != 0) continue; /* OpenSim flags it: no target */
            double F = csv_num(mus, r, cf), e = fabs(json_number(out, name, "tendon_force") - F);
            double tol = fmax(0.01 * fabs(F), 1.0);
            worst_force = fmax(worst_force, e / tol);
            forces++;
        }
        free(out);
        remove(mot);
    }
    printf("  gait2392, %d poses: body origins %.3g m, MTU lengths %.3g m, knee moment arms %.3g m, "
           "tendon forces %.3g of the tolerance (%d compared)\n",
           poses->nrow, worst_body, worst_len, worst_r, worst_force, forces);
    CHECK(worst_body < 1e-6, "body origins within 1e-6 m");
    CHECK(worst_len < 1e-6, "MTU lengths within 1e-6 m");
    CHECK(worst_r < 1e-5, "moment arms within 1e-5 m");
    CHECK(forces > 400 && worst_force <= 1.0, "tendon forces within 1 %% or 1 N");
    csv_free(poses);
    csv_free(bodies);
    csv_free(mus);
}

TEST(info_summary_and_errors)
{
    int st;
    char *out = run(TOOL " models/fullbody92.osim --json", &st);
    CHECK(out && st == 0, "summary runs");
    if (out) {
        CHECK(json_number(out, NULL, "ndof") == 31, "fullbody92 has 31 DOF");
        int nm = 0;
        const char *m = strstr(out, "\"muscles\": [");
        for (const char *s = m; s && *s && *s != ']'; s++) nm += *s == ',';
        CHECK(m && nm + 1 == 92, "92 muscles (%d)", nm + 1);
        free(out);
    }
    out = run(TOOL " models/nonexistent.osim 2>&1", &st);
    CHECK(out && st != 0 && strstr(out, "models/nonexistent.osim"), "a missing model fails with its name: %s", out);
    free(out);
    out = run(TOOL " " MODEL " --pose tests/gs_test.h --muscles 2>&1", &st);
    CHECK(out && st != 0 && strstr(out, "tests/gs_test.h:"), "a bad pose file fails with file:line: %s", out);
    free(out);
    out = run(TOOL " " MODEL " --pose data/walk_fullbody92.mot --time 9 2>&1", &st);
    CHECK(out && st != 0 && strstr(out, "time 9 s is outside the file's span"), "a time outside the file: %s", out);
    free(out);
    out = run(TOOL " " MODEL " --scale 1e308 1e308 2>&1", &st);
    CHECK(out && st != 0 && strstr(out, "must be in"), "absurd scale factors are refused: %s", out);
    free(out);
    out = run(TOOL " " MODEL " --bogus 2>&1", &st);
    CHECK(out && st != 0 && strstr(out, "--bogus"), "an unknown flag is named: %s", out);
    free(out);
}

/* JSON has no NaN or infinity: they print as null, and the writer says it did. */
TEST(json_numbers_are_null_when_not_finite)
{
    char buf[128] = "";
    FILE *f = fmemopen(buf, sizeof buf, "w");
    CHECK(f != NULL, "fmemopen");
    if (!f) return;
    int nulls = gs_json_number(f, "%.3g", 1.5);
    fputc(' ', f);
    nulls += gs_json_number(f, "%.3g", NAN);
    fputc(' ', f);
    nulls += gs_json_number(f, "%.3g", -INFINITY);
    fclose(f);
    CHECK(!strcmp(buf, "1.5 null null") && nulls == 2, "wrote \"%s\", %d nulls", buf, nulls);
}

int main(void)
{
    RUN(json_numbers_are_null_when_not_finite);
    RUN(info_at_oracle_poses_matches_opensim);
    RUN(info_summary_and_errors);
    return TEST_SUMMARY();
}
