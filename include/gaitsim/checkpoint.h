/* gaitsim/checkpoint.h: one file that resumes a PPO run exactly.
 *
 * Layout (little-endian; docs/learning.md lists every field):
 *   header, 32 bytes: magic "GSPPOCKP", u32 version, u32 header size (32),
 *                     u64 payload size, u32 CRC-32 of the payload, u32 CRC-32 of bytes 0..27
 *   payload: configuration, architecture, counters, RNG states, normaliser statistics,
 *            parameters, Adam moments.
 * Written to a temporary file in the same folder, fsynced, renamed over the old file and
 * the folder fsynced: a crash at any moment leaves the old or the new checkpoint. */
#ifndef GAITSIM_CHECKPOINT_H
#define GAITSIM_CHECKPOINT_H

#include <stddef.h>
#include <stdint.h>

#include "gaitsim/ppo.h"

#define GS_CHECKPOINT_VERSION 1
#define GS_CHECKPOINT_HEADER 32

/* CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320), crc = 0 to start. */
uint32_t gs_crc32(uint32_t crc, const void *data, size_t n);

/* 0, or -1 with a message naming the file and the failing step. */
int gs_checkpoint_save(const gs_ppo *p, const char *path, char *err, size_t errsz);
/* The training configuration stored in a checkpoint, to create a matching trainer. */
int gs_checkpoint_read_config(const char *path, gs_ppo_config *cfg, char *err, size_t errsz);
/* Restores parameters, Adam moments, normaliser, counters and RNG states into p (whose
 * configuration stays; create p from gs_checkpoint_read_config to resume exactly). A file that is not a checkpoint, truncated, corrupted
 * (checksum), of another version, or of another architecture or task is refused with a
 * message that says which, and p is left unchanged. */
int gs_checkpoint_load(gs_ppo *p, const char *path, char *err, size_t errsz);

#endif
