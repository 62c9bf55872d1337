#include "dl.h"
#include <dlfcn.h>
#include <stdio.h>

int srv_dl_load(const char *soname, const char *what, const char *purpose, const char *const *names,
                void **const *slots, size_t n, char *why, size_t whylen) {
    void *lib = dlopen(soname, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        const char *e = dlerror();
        snprintf(why, whylen, "cannot load %s (%s)%s: %s", what, soname, purpose,
                 e ? e : "dlopen failed");
        return -1;
    }
    for (size_t i = 0; i < n; i++) {
        void *p = dlsym(lib, names[i]);
        if (!p) {
            snprintf(why, whylen, "cannot load %s (%s): no symbol %s", what, soname, names[i]);
            return -1;
        }
        *slots[i] = p;
    }
    return 0;
}
