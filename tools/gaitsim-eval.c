/* gaitsim-eval: the paper's experiments as batch jobs, its measures and its statistics
 * (Koo, Hwangbo & Koo, Sci Rep 2023).
 *
 * Two modes that print alike (gs_survival_print, gs_survival_print_json):
 *   --stats COUNTS.csv   survival counts given in a file (published tables re-analysed);
 *   --scenario ...       the experiment itself (gs_experiment, include/gaitsim/eval.h):
 *                        every controller x condition x trial is run, the survival table
 *                        is filled from the trials, and the measures go to
 *                        DIR/summary.json, DIR/trials.csv and the figures.
 * docs/evaluation.md describes both; this file parses the flags and prints.
 *
 * Under mpirun or srun the trials are dealt out over the ranks (trial i to rank i mod R,
 * the recorded one to rank 0), which send their measures to rank 0; rank 0 alone prints
 * and writes, and the files are those of one process (docs/cluster.md).
 *
 * Exit status: 0 done, 1 bad input file (model, reference, checkpoint, counts) or an
 * output that could not be written, 2 bad command line. */
#include "gaitsim/datadir.h"
#include "gaitsim/dist.h"
#include "gaitsim/eval.h"
#include "gaitsim/stream.h"
#include "gaitsim/term.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char usage_text[] =
    "usage:\n"
    "  gaitsim-eval --stats COUNTS.csv [--json] [--alpha A]\n"
    "      Survival statistics on counts given in a file, so that published tables can be\n"
    "      re-analysed. COUNTS.csv: a header `controller,<condition>,...` and one row per\n"
    "      controller whose cells are `survived/n` (for example 24/100); blank lines and\n"
    "      lines starting with # are ignored. Prints the controllers x conditions table,\n"
    "      then Pearson chi-squared tests of independence (no continuity correction) on\n"
    "      the controllers x {survived, fell} table pooled over the conditions and per\n"
    "      condition, then pairwise 2x2 tests of every pair of controllers on the pooled\n"
    "      table, Bonferroni-corrected by the number of pairs at level A (default 0.05).\n"
    "      --json prints {\"pooled\": {\"chi2\", \"dof\", \"p\"}, \"per_condition\": {condition:\n"
    "      {\"chi2\", \"dof\", \"p\"}}, \"pairwise\": [{\"a\", \"b\", \"chi2\", \"p\", \"p_bonferroni\",\n"
    "      \"significant\"}]} instead.\n"
    "\n"
    "  gaitsim-eval --model M --policy NAME=CHECKPOINT [--policy NAME=CHECKPOINT ...]\n"
    "               --scenario flat|slippery|uneven [--friction LIST] [--height-scale LIST]\n"
    "               [--trials N] [--duration S] [--seed S] [--threads T] --out DIR\n"
    "               [--record NAME:CONDITION:TRIAL] [--reference MOT] [--emg STO]\n"
    "               [--stiffness-every K] [--alpha A] [--clipped-mean] [--rank-timeout S]\n"
    "      Runs one of the paper's experiments on a set of controllers (checkpoints of the\n"
    "      gait task on model M; each acts deterministically: its excitations are the mean\n"
    "      of what its Gaussian policy delivers once clipped to [0, 1], or with\n"
    "      --clipped-mean the policy mean clipped): flat (mu 0.8, or --friction),\n"
    "      slippery (5 m run-in at mu 0.8, then each mu of --friction, default\n"
    "      0.20,0.25,0.30,0.35,0.40, 100 trials), uneven (5 m flat, then Perlin terrain at\n"
    "      each --height-scale, default 0.01,0.02,0.03,0.04 m, 10 trials; flat: 10 trials).\n"
    "      Trials last S seconds (default 20); trial k of condition j starts at a phase of\n"
    "      the reference (and, uneven, on a terrain) drawn from a seed made of --seed\n"
    "      (default 1), j and k: the same for every controller, recorded in trials.csv,\n"
    "      and the results do not depend on --threads (default 1). Prints the survival\n"
    "      table with the tests above under it and one-way ANOVAs of the measures across\n"
    "      controllers; writes DIR/summary.json, DIR/trials.csv and DIR/*.svg; --record\n"
    "      writes that trial's coordinates (record_NAME_CONDITION_TRIAL.mot, degrees) and\n"
    "      muscle states (..._states.sto) for OpenSim. --reference defaults to\n"
    "      data/walk_<model file name>.mot, --emg to data/electromyography.sto (\"\": none);\n"
    "      joint stiffness is sampled every K control steps (default 1). Under mpirun the\n"
    "      trials are dealt out over the ranks (--threads each), with the same files;\n"
    "      --rank-timeout S: seconds to wait for a rank before ending the job (default 600).\n";

static gs_dist *job; /* the MPI job, or this process alone */

/* ---- --stats ---- */

static int stats_mode(const char *path, int json, double alpha)
{
    gs_survival_table t;
    char err[4400];
    if (gs_survival_read(path, &t, err, sizeof err) != 0) {
        fprintf(stderr, "gaitsim-eval: %s\n", err);
        return 1;
    }
    gs_survival_tests r;
    int rc = 0;
    if (gs_survival_test(&t, alpha, &r) != 0) {
        fprintf(stderr, "gaitsim-eval: %s: the tests failed (out of memory)\n", path);
        rc = 1;
    } else {
        if (json) gs_survival_print_json(stdout, &t, &r);
        else gs_survival_print(stdout, path, &t, &r);
        gs_survival_tests_free(&r);
    }
    gs_survival_table_free(&t);
    if (fflush(stdout) != 0 || ferror(stdout)) {
        fprintf(stderr, "gaitsim-eval: error writing the report to standard output\n");
        rc = 1;
    }
    return rc;
}

/* ---- scenario runs ---- */

typedef struct {
    gs_experiment_settings s;
    char name[GS_EXPERIMENT_MAX_CONTROLLERS][64]; /* the --policy names s points to */
    const char *emg_path;                         /* NULL: none */
    int have_scenario;
    double rank_timeout;
    gs_stream_flags lcm; /* --lcm: stream trial events and the survival table */
} run_options;

/* The progress bar, redrawn in place; on a terminal cut to its width by leaving out the
 * bar and the elapsed time first. */
static void progress(const gs_experiment_progress *p, void *user)
{
    int width = 30, fill = p->count ? width * p->done / p->count : width, columns = *(const int *)user;
    char bar[64], t[5][64], line[512];
    bar[0] = '[';
    for (int i = 0; i < width; i++) bar[1 + i] = i < fill ? '#' : '.';
    snprintf(bar + 1 + width, sizeof bar - 1 - width, "] ");
    snprintf(t[0], sizeof t[0], "%d/%d trials%s", p->done, p->count, gs_dist_size(job) > 1 ? " of rank 0" : "");
    snprintf(t[1], sizeof t[1], ", %d falls", p->falls);
    snprintf(t[2], sizeof t[2], ", %.0f s elapsed", p->elapsed_s);
    snprintf(t[3], sizeof t[3], ", ETA %.0f s", p->eta_s);
    gs_term_piece piece[] = {{bar, 2}, {t[0], 0}, {t[1], 1}, {t[2], 2}, {t[3], 0}, {"   ", 3}};
    fprintf(stderr, "%s%s", columns ? "\r\033[K" : "\r", gs_term_fit(line, sizeof line, piece, 6, columns));
    if (p->done == p->count) fputc('\n', stderr);
    fflush(stderr);
}

/* Rank 0, every trial in hand: the timing line, the failures, the report and the files. */
static int finish_run(gs_experiment *x, const run_options *o)
{
    char err[4400];
    gs_experiment_totals n = gs_experiment_totals_of(x);
    fprintf(stderr, "gaitsim-eval: %d trials, %.2f s simulated in %.2f s wall (%.3f wall s per simulated s)\n",
            n.trials, n.simulated_s, n.wall_s, n.simulated_s > 0 ? n.wall_s / n.simulated_s : 0);
    for (int i = 0; i < n.trials; i++)
        if (gs_experiment_trial_error(x, i)) fprintf(stderr, "gaitsim-eval: trial %d: %s\n", i, gs_experiment_trial_error(x, i));
    if (gs_experiment_report(x, stdout, err, sizeof err)) {
        fprintf(stderr, "gaitsim-eval: %s\n", err);
        return 1;
    }
    int rc = 0, recorded;
    uint64_t seed;
    if (gs_experiment_write(x, &recorded, err, sizeof err)) {
        fprintf(stderr, "gaitsim-eval: %s\n", err);
        rc = 1;
    } else if (recorded) {
        const char *base = gs_experiment_record(x, &seed);
        fprintf(stderr, "gaitsim-eval: recorded %s.mot and %s_states.sto (seed %llu)\n", base, base,
                (unsigned long long)seed);
    }
    gs_table *emg = o->emg_path ? gs_storage_read(o->emg_path, err, sizeof err) : NULL;
    if (o->emg_path && !emg) fprintf(stderr, "gaitsim-eval: no EMG beside the activations: %s\n", err);
    if (gs_experiment_write_figures(x, emg, err, sizeof err)) {
        fprintf(stderr, "gaitsim-eval: %s\n", err);
        rc = 1;
    }
    gs_table_free(emg);
    return rc;
}

static int scenario_mode(run_options *o)
{
    const gs_experiment_settings *s = &o->s;
    char err[4400];
    int rank = gs_dist_rank(job), rc = 1, ran = 0, columns = gs_term_columns(fileno(stderr));
    gs_stream *lcm = NULL;
    gs_experiment *x = gs_experiment_open(s, job, err, sizeof err);
    if (!x) {
        fprintf(stderr, "gaitsim-eval: %s\n", err);
        goto out;
    }
    lcm = rank ? NULL : gs_stream_open_flags(&o->lcm, err, sizeof err);
    if (o->lcm.enabled && !lcm && rank == 0) {
        fprintf(stderr, "gaitsim-eval: %s\n", err);
        if (o->lcm.required) goto out;
    }
    gs_experiment_set_stream(x, lcm);
    if (rank == 0) gs_experiment_watch_progress(x, progress, &columns);
    if (rank == 0 && gs_dist_launched(job))
        fprintf(stderr, "gaitsim-eval: %d ranks x %d threads, %d trials\n", gs_dist_size(job), s->threads,
                s->nctrl * s->ncond * s->trials);
    if (rank == 0)
        fprintf(stderr, "gaitsim-eval: %s, %d controller(s) x %d condition(s) x %d trial(s) of %g s on %d thread(s)\n",
                gs_scenario_name(s->scenario), s->nctrl, s->ncond, s->trials, s->duration, s->threads);
    ran = gs_experiment_run(x, err, sizeof err) == 0;
    if (!ran) fprintf(stderr, "gaitsim-eval: rank %d (%s): %s\n", rank, gs_dist_host(job, rank), err);
    else rc = rank ? 0 : finish_run(x, o);
out:
    gs_stream_close(lcm);
    gs_experiment_close(x);
    if (rc && !ran && gs_dist_size(job) > 1) gs_dist_abort(job, rc); /* the other ranks wait for this one */
    return rc;
}

/* ---- command line ---- */

static int usage_error(const char *fmt, const char *arg)
{
    if (gs_dist_rank(job)) return 2;
    fprintf(stderr, "gaitsim-eval: ");
    fprintf(stderr, fmt, arg);
    fprintf(stderr, "\n\n%s", usage_text);
    return 2;
}

/* Comma-separated numbers in [lo, hi] into out (at most cap). Returns the count, or -1. */
static int parse_list(const char *s, double lo, double hi, double *out, int cap)
{
    int n = 0;
    const char *p = s;
    for (;;) {
        char *end;
        errno = 0;
        double v = strtod(p, &end);
        if (errno || end == p || !(v >= lo && v <= hi) || n >= cap) return -1;
        out[n++] = v;
        if (*end == '\0') return n;
        if (*end != ',') return -1;
        p = end + 1;
    }
}

static int parse_int(const char *s, long lo, long hi, long *out)
{
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (errno || end == s || *end || v < lo || v > hi) return -1;
    *out = v;
    return 0;
}

/* data/walk_<model file stem>.mot, looked up as gaitsim/datadir.h says. 0, or -1 after
 * printing where it was looked for. */
static int default_reference(const char *model, char *out, size_t n)
{
    const char *base = strrchr(model, '/');
    base = base ? base + 1 : model;
    size_t len = strcspn(base, ".");
    char rel[512], err[8192];
    snprintf(rel, sizeof rel, "data/walk_%.*s.mot", (int)len, base);
    if (gs_data_find(rel, out, n, err, sizeof err) == 0) return 0;
    fprintf(stderr, "gaitsim-eval: the reference walk of %s (--reference MOT to name one): %s\n", model, err);
    return -1;
}

/* NAME:CONDITION:TRIAL against the controllers and conditions. */
static int parse_record(gs_experiment_settings *o, const char *spec)
{
    char buf[256];
    snprintf(buf, sizeof buf, "%s", spec);
    char *c1 = strchr(buf, ':'), *c2 = c1 ? strrchr(buf, ':') : NULL;
    if (!c1 || c2 == c1) return usage_error("--record: expected NAME:CONDITION:TRIAL, got '%s'", spec);
    *c1 = *c2 = '\0';
    o->rec_ctrl = -1;
    for (int c = 0; c < o->nctrl; c++)
        if (strcmp(o->ctrl_name[c], buf) == 0) o->rec_ctrl = c;
    if (o->rec_ctrl < 0) return usage_error("--record: no --policy is named '%s'", buf);
    char *end;
    double v = strtod(c1 + 1, &end);
    o->rec_cond = -1;
    for (int j = 0; *end == '\0' && end != c1 + 1 && j < o->ncond; j++)
        if (fabs(o->cond[j] - v) < 1e-9) o->rec_cond = j;
    if (o->rec_cond < 0) return usage_error("--record: '%s' is not one of the scenario's conditions", c1 + 1);
    long k;
    if (parse_int(c2 + 1, 0, o->trials - 1, &k)) return usage_error("--record: trial '%s' is not in 0..trials-1", c2 + 1);
    o->rec_trial = (int)k;
    return 0;
}

static int run(int argc, char **argv)
{
    const char *stats_path = NULL, *friction = NULL, *heights = NULL, *record = NULL;
    int json = 0, scenario_flags = 0;
    char ref_default[4096];
    static char emg_default[4096], emg_err[8192];
    static run_options ro;
    gs_experiment_settings *s = &ro.s;
    s->alpha = 0.05;
    s->trials = -1;
    s->duration = 20.0;
    s->seed = 1;
    s->threads = 1;
    s->stiffness_every = 1;
    ro.rank_timeout = 600;
    s->rec_ctrl = s->rec_cond = s->rec_trial = -1;
    gs_data_find("data/electromyography.sto", emg_default, sizeof emg_default, emg_err, sizeof emg_err);
    ro.emg_path = emg_default; /* not found: the figures say so */
    ro.lcm = (gs_stream_flags)GS_STREAM_FLAGS_INIT;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        char lcm_err[512];
        int lr = gs_stream_parse_flag(&ro.lcm, argc, argv, &i, lcm_err, sizeof lcm_err);
        if (lr < 0) return usage_error("%s", lcm_err);
        if (lr > 0) { scenario_flags++; continue; }
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            fputs(usage_text, stdout);
            fputs("live streaming (docs/lcm.md):\n", stdout);
            fputs(gs_stream_flags_usage, stdout);
            return 0;
        }
        if (strcmp(a, "--json") == 0) {
            json = 1;
            continue;
        }
        if (strcmp(a, "--clipped-mean") == 0) {
            s->clipped_mean = 1;
            scenario_flags++;
            continue;
        }
        static const char *const with_value[] = {"--stats", "--alpha", "--model", "--reference", "--policy",
                                                 "--scenario", "--friction", "--height-scale", "--trials",
                                                 "--duration", "--seed", "--threads", "--out", "--record",
                                                 "--emg", "--stiffness-every", "--rank-timeout"};
        int known = 0;
        for (size_t k = 0; k < sizeof with_value / sizeof with_value[0]; k++) known |= strcmp(a, with_value[k]) == 0;
        if (!known) return usage_error("unknown option '%s'", a);
        if (i + 1 >= argc || !strncmp(argv[i + 1], "--", 2)) return usage_error("%s needs a value", a);
        const char *v = argv[++i];
        long n;
        scenario_flags += strcmp(a, "--stats") != 0 && strcmp(a, "--alpha") != 0;
        if (strcmp(a, "--stats") == 0) {
            stats_path = v;
        } else if (strcmp(a, "--alpha") == 0) {
            char *end;
            errno = 0;
            s->alpha = strtod(v, &end);
            if (errno || end == v || *end || !(s->alpha > 0.0 && s->alpha < 1.0))
                return usage_error("--alpha: expected a significance level in (0, 1), got '%s'", v);
        } else if (strcmp(a, "--model") == 0) {
            s->model_path = v;
        } else if (strcmp(a, "--reference") == 0) {
            s->ref_path = v;
        } else if (strcmp(a, "--emg") == 0) {
            ro.emg_path = *v ? v : NULL;
        } else if (strcmp(a, "--policy") == 0) {
            const char *eq = strchr(v, '=');
            if (!eq || eq == v || !eq[1] || (size_t)(eq - v) >= sizeof ro.name[0])
                return usage_error("--policy: expected NAME=CHECKPOINT (a name of 1 to 63 characters), got '%s'", v);
            if (s->nctrl >= GS_EXPERIMENT_MAX_CONTROLLERS) return usage_error("--policy: at most 16 controllers (%s)", v);
            char *name = ro.name[s->nctrl];
            snprintf(name, sizeof ro.name[0], "%.*s", (int)(eq - v), v);
            for (const char *p = name; *p; p++)
                if (!isalnum((unsigned char)*p) && *p != '-' && *p != '_' && *p != '.')
                    return usage_error("--policy: a name uses letters, digits, '-', '_' and '.', got '%s'", v);
            for (int k = 0; k < s->nctrl; k++)
                if (strcmp(s->ctrl_name[k], name) == 0) return usage_error("--policy: the name of '%s' is taken", v);
            s->ctrl_name[s->nctrl] = name;
            s->ctrl_path[s->nctrl] = eq + 1;
            s->nctrl++;
        } else if (strcmp(a, "--scenario") == 0) {
            if (gs_scenario_parse(v, &s->scenario))
                return usage_error("--scenario: expected flat, slippery or uneven, got '%s'", v);
            ro.have_scenario = 1;
        } else if (strcmp(a, "--friction") == 0) {
            friction = v;
        } else if (strcmp(a, "--height-scale") == 0) {
            heights = v;
        } else if (strcmp(a, "--trials") == 0) {
            if (parse_int(v, 1, 100000, &n)) return usage_error("--trials: expected an integer in 1..100000, got '%s'", v);
            s->trials = (int)n;
        } else if (strcmp(a, "--duration") == 0) {
            char *end;
            s->duration = strtod(v, &end);
            if (end == v || *end || !(s->duration > 0 && s->duration <= 3600))
                return usage_error("--duration: expected seconds in (0, 3600], got '%s'", v);
        } else if (strcmp(a, "--seed") == 0) {
            char *end;
            errno = 0;
            unsigned long long seed = strtoull(v, &end, 10);
            if (errno || end == v || *end || *v == '-') return usage_error("--seed: expected a non-negative integer, got '%s'", v);
            s->seed = seed;
        } else if (strcmp(a, "--threads") == 0) {
            if (parse_int(v, 1, 256, &n)) return usage_error("--threads: expected an integer in 1..256, got '%s'", v);
            s->threads = (int)n;
        } else if (strcmp(a, "--rank-timeout") == 0) {
            char *end;
            ro.rank_timeout = strtod(v, &end);
            if (end == v || *end || !(ro.rank_timeout >= 1 && ro.rank_timeout <= 1e6))
                return usage_error("--rank-timeout: expected seconds in [1, 10^6], got '%s'", v);
        } else if (strcmp(a, "--stiffness-every") == 0) {
            if (parse_int(v, 1, 1000000, &n)) return usage_error("--stiffness-every: expected an integer >= 1, got '%s'", v);
            s->stiffness_every = (int)n;
        } else if (strcmp(a, "--out") == 0) {
            s->out_dir = v;
        } else {
            record = v;
        }
    }
    if (stats_path && scenario_flags) return usage_error("%s", "--stats re-analyses a file: give it without the scenario flags");
    if (stats_path) return gs_dist_rank(job) ? 0 : stats_mode(stats_path, json, s->alpha);
    if (!scenario_flags) return usage_error("%s", "nothing to do: give --stats COUNTS.csv or a scenario run");
    if (!s->model_path) return usage_error("%s", "a scenario run needs --model M");
    if (!s->nctrl) return usage_error("%s", "a scenario run needs at least one --policy NAME=CHECKPOINT");
    if (!ro.have_scenario) return usage_error("%s", "a scenario run needs --scenario flat|slippery|uneven");
    if (!s->out_dir) return usage_error("%s", "a scenario run needs --out DIR");
    if (friction && s->scenario == GS_SCENARIO_UNEVEN) return usage_error("%s", "--friction is for flat and slippery");
    if (heights && s->scenario != GS_SCENARIO_UNEVEN) return usage_error("%s", "--height-scale is for uneven");
    static const double slippery[] = {0.20, 0.25, 0.30, 0.35, 0.40}, uneven[] = {0.01, 0.02, 0.03, 0.04};
    if (s->scenario == GS_SCENARIO_UNEVEN) {
        s->ncond = heights ? parse_list(heights, 0.0, 0.5, s->cond, 64) : 4;
        if (s->ncond < 0) return usage_error("--height-scale: expected comma-separated heights in [0, 0.5] m, got '%s'", heights);
        if (!heights) memcpy(s->cond, uneven, sizeof uneven);
    } else {
        s->ncond = friction ? parse_list(friction, 0.0, 10.0, s->cond, 64) : s->scenario == GS_SCENARIO_FLAT ? 1 : 5;
        if (s->ncond < 0) return usage_error("--friction: expected comma-separated coefficients in [0, 10], got '%s'", friction);
        if (!friction) {
            if (s->scenario == GS_SCENARIO_FLAT) s->cond[0] = GS_EVAL_RUN_IN_MU;
            else memcpy(s->cond, slippery, sizeof slippery);
        }
    }
    for (int j = 0; j < s->ncond; j++)
        for (int k = 0; k < j; k++)
            if (fabs(s->cond[j] - s->cond[k]) < 1e-9)
                return usage_error("%s", "the condition list names one condition twice");
    if (s->trials < 0) s->trials = s->scenario == GS_SCENARIO_SLIPPERY ? 100 : 10;
    if (record && parse_record(s, record)) return 2;
    if (!s->ref_path) {
        if (default_reference(s->model_path, ref_default, sizeof ref_default)) return 1;
        s->ref_path = ref_default;
    }
    gs_dist_set_timeout(job, ro.rank_timeout);
    return scenario_mode(&ro);
}

int main(int argc, char **argv)
{
    char err[512];
    job = gs_dist_open(&argc, &argv, err, sizeof err);
    if (!job) {
        fprintf(stderr, "gaitsim-eval: %s\n", err);
        return 1;
    }
    int rc = run(argc, argv);
    gs_dist_close(job);
    return rc;
}
