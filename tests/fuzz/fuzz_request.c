/* fuzz_request: libFuzzer target for the job-request parser and validator
 * (api_request_parse, api_modal_request_parse). Every input goes through
 * fuzz_check_request (check_request.c); a broken invariant prints what broke and aborts, so
 * libFuzzer keeps the input as a crash artifact. ASan and UBSan catch the rest.
 * Built only with -DDT_FUZZ=ON and clang (build/fuzz); run by tests/fuzz/run.sh. */
#include "check_request.h"
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    const char *why = fuzz_check_request(data, size);
    if (why) {
        fprintf(stderr, "fuzz_request: invariant broken: %s\n", why);
        abort();
    }
    return 0;
}
