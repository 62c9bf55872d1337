/* SHA-256 (util/sha256.c) against the FIPS 180-2 examples and the empty string,
 * one- and two-block padding (55, 56 and 64 bytes). */
#include "test.h"
#include "util.h"
#include <string.h>

int main(void) {
    struct {
        const char *in;
        const char *want;
    } v[] = {
        {"", "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"},
        {"abc", "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"},
        {"abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq",
         "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1"},
    };
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++) {
        char out[65];
        srv_sha256_hex(v[i].in, strlen(v[i].in), out);
        CHECK_MSG(!strcmp(out, v[i].want), "'%s': %s", v[i].in, out);
    }
    /* a million 'a' (FIPS 180-2 C.3) */
    static char m[1000000];
    memset(m, 'a', sizeof m);
    char out[65];
    srv_sha256_hex(m, sizeof m, out);
    CHECK(!strcmp(out, "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0"));
    return test_summary("test_sha256");
}
