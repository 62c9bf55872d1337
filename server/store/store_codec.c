/* store_codec: the column codecs every job row and result set uses: a summary deflated (4
 * bytes of length, then zlib; plain JSON text of rows written before is read as it is) and a
 * vector of float64 as little-endian bytes. */
#include "store_internal.h"
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

void srv_store_bind_summary_(srv_stmt *s, int i, const char *summary) {
    if (!summary) {
        srv_stmt_null(s, i);
        return;
    }
    size_t n = strlen(summary);
    uLongf cap = compressBound((uLong)n);
    unsigned char *z = malloc(cap + 4);
    if (!z || n > 0xffffffffu ||
        compress2(z + 4, &cap, (const Bytef *)summary, (uLong)n, 6) != Z_OK) {
        free(z);
        srv_stmt_blob(s, i, summary, n); /* stored as it is (read back as text) */
        return;
    }
    for (int k = 0; k < 4; k++)
        z[k] = (unsigned char)(n >> (8 * k));
    srv_stmt_blob(s, i, z, cap + 4);
    free(z);
}

char *srv_store_col_summary_(srv_stmt *s, int i) {
    if (srv_stmt_is_null(s, i)) return NULL;
    size_t zl = 0;
    const unsigned char *z = srv_stmt_col_blob(s, i, &zl);
    /* Deflated: 4 bytes of length, then a zlib header (CM 8, header a multiple of 31). JSON
     * text (SQLite rows written before) begins {" and a key: never such a header. */
    int deflated = z && zl >= 6 && (z[4] & 0x0f) == 8 && ((z[4] << 8) | z[5]) % 31 == 0;
    if (!deflated) {
        char *t = malloc(zl + 1);
        if (!t) return NULL;
        if (zl) memcpy(t, z, zl);
        t[zl] = 0;
        return t;
    }
    uLongf n = (uLongf)z[0] | (uLongf)z[1] << 8 | (uLongf)z[2] << 16 | (uLongf)z[3] << 24;
    char *out = malloc((size_t)n + 1);
    uLongf got = n;
    if (!out || uncompress((Bytef *)out, &got, z + 4, (uLong)(zl - 4)) != Z_OK || got != n) {
        free(out);
        return NULL;
    }
    out[n] = 0;
    return out;
}

void srv_store_bind_doubles_(srv_stmt *s, int i, const double *v, size_t n) {
    unsigned char *b = v && n ? malloc(n * 8) : NULL;
    if (!b) {
        srv_stmt_null(s, i);
        return;
    }
    for (size_t k = 0; k < n; k++) {
        uint64_t u;
        memcpy(&u, &v[k], 8);
        for (int j = 0; j < 8; j++)
            b[8 * k + (size_t)j] = (unsigned char)(u >> (8 * j));
    }
    srv_stmt_blob(s, i, b, n * 8);
    free(b);
}

double *srv_store_col_doubles_(srv_stmt *s, int i, size_t *n) {
    *n = 0;
    if (srv_stmt_is_null(s, i)) return NULL;
    size_t bytes = 0;
    const unsigned char *b = srv_stmt_col_blob(s, i, &bytes);
    if (!b || !bytes || bytes % 8) return NULL;
    double *v = malloc(bytes);
    if (!v) return NULL;
    for (size_t k = 0; k < bytes / 8; k++) {
        uint64_t u = 0;
        for (int j = 0; j < 8; j++)
            u |= (uint64_t)b[8 * k + (size_t)j] << (8 * j);
        memcpy(&v[k], &u, 8);
    }
    *n = bytes / 8;
    return v;
}
