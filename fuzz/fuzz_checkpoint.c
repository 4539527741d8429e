/* fuzz_checkpoint: a checkpoint as gaitsim-eval reads it (gs_checkpoint_load_policy) and
 * its training configuration as --resume reads it (gs_checkpoint_read_config). The two
 * CRCs of the header (bytes 24-31: of the payload, of the first 28 bytes; src/learn/checkpoint.c)
 * are recomputed first, so that the mutations reach the code behind the checksums; the
 * checksum test itself is the fuzz suite's (tests/test_fuzz.c). */
#include "fuzz.h"
#include "gaitsim/checkpoint.h"

#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    uint8_t *d = malloc(size + 1);
    if (!d) return 0;
    memcpy(d, data, size);
    if (size >= 32) {
        uint64_t plen;
        memcpy(&plen, d + 16, 8);
        if (plen <= size - 32) {
            uint32_t pcrc = gs_crc32(0, d + 32, (size_t)plen);
            memcpy(d + 24, &pcrc, 4);
            uint32_t hcrc = gs_crc32(0, d, 28);
            memcpy(d + 28, &hcrc, 4);
        }
    }
    const char *path = fuzz_file("checkpoint.ckpt", d, size);
    free(d);
    if (!path) return 0;
    char err[1024];
    gs_policy_checkpoint pol;
    if (gs_checkpoint_load_policy(path, NULL, 0, 0, &pol, err, sizeof err) == 0) gs_policy_checkpoint_free(&pol);
    gs_ppo_config cfg;
    gs_checkpoint_read_config(path, &cfg, err, sizeof err);
    unlink(path);
    return 0;
}
