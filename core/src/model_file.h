/*
 * model_file.h — the .hsm model file layout (docs/formats.md), shared by
 * model_file.c and the tests that build malformed files by hand.
 */
#ifndef HS_MODEL_FILE_H
#define HS_MODEL_FILE_H

#include "model.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HS__HSM_MAGIC "HSMODEL" /* 8 bytes with its NUL */
#define HS__HSM_FORMAT_VERSION 1u /* the newest format version this library reads and writes */
#define HS__HSM_HEADER_SIZE 40    /* fixed header; the section table follows it */
#define HS__HSM_ENTRY_SIZE 24     /* one section table entry */
#define HS__HSM_MAX_SECTIONS 64u
#define HS__HSM_MAX_META (16u << 20)               /* metadata bytes */
#define HS__HSM_MAX_FILE ((uint64_t)1 << 30)       /* 1 GiB */
#define HS__HSM_DOF_RECORD 80                      /* bytes per DOFS entry */

/* Header field offsets. */
enum {
    HS__HSM_OFF_MAGIC = 0,
    HS__HSM_OFF_FORMAT = 8,
    HS__HSM_OFF_WRITER = 12,
    HS__HSM_OFF_FLAGS = 16,
    HS__HSM_OFF_COUNT = 20,
    HS__HSM_OFF_SIZE = 24,
    HS__HSM_OFF_CHECKSUM = 32
};

/* The file checksum: 64-bit FNV-1a over every byte of the file except the
 * checksum field itself (bytes 32..39), i.e. bytes [0, 32) then
 * [40, size). size must be >= HS__HSM_HEADER_SIZE. */
uint64_t hs__hsm_checksum(const uint8_t *data, size_t size);

/* Little-endian field access (any alignment). */
static inline uint32_t hs__le32(const uint8_t *p) {
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static inline uint64_t hs__le64(const uint8_t *p) { return (uint64_t)hs__le32(p) | (uint64_t)hs__le32(p + 4) << 32; }
static inline void hs__put_le32(uint8_t *p, uint32_t v) {
    p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); p[2] = (uint8_t)(v >> 16); p[3] = (uint8_t)(v >> 24);
}
static inline void hs__put_le64(uint8_t *p, uint64_t v) {
    hs__put_le32(p, (uint32_t)v);
    hs__put_le32(p + 4, (uint32_t)(v >> 32));
}

#ifdef __cplusplus
}
#endif
#endif
