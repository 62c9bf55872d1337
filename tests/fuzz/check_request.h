/* The invariants the job-request fuzzer checks, shared by the libFuzzer target
 * (fuzz_request.c) and the plain replay of the corpus and regressions (replay.c). */
#ifndef FUZZ_CHECK_REQUEST_H
#define FUZZ_CHECK_REQUEST_H
#include <stddef.h>

/* Runs api_request_parse and api_modal_request_parse on the bytes and checks what must hold
 * whatever they are (see check_request.c). Returns NULL when every invariant holds, else a
 * static description of the first one broken. */
const char *fuzz_check_request(const unsigned char *data, size_t size);

#endif
