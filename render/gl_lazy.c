/* gl_lazy.c: the OSMesa and OpenGL entry points the renderer uses, loaded on first use.
 *
 * Why: libOSMesa pulls in LLVM (libLLVM, libz3, libxml2, ICU, libstdc++): linked directly,
 * the dynamic loader maps and relocates them at every start of every drivetrain command,
 * ~70 ms of CPU and ~3400 page faults here, before main, even for `drivetrain run`, which never
 * draws (it was a fifth of a whole run). So the binary does not link libOSMesa; these
 * definitions stand in for its functions and forward to the real ones, which are resolved
 * all at once (dlopen of DT_OSMESA_SONAME, then dlsym of each) on the first call of any of
 * them, under pthread_once. When the library or one of its symbols is missing,
 * OSMesaCreateContextExt returns NULL (the renderer reports RENDER_EGL, "OSMesaCreateContextExt
 * failed") and no other entry point is ever reached (each needs a current context); they are
 * no-ops returning 0 if one were. The prototypes are the headers' own, so the compiler checks
 * every signature. */
#define GL_GLEXT_PROTOTYPES 1
#include <GL/osmesa.h>
#include <dlfcn.h>
#include <pthread.h>
#include <stddef.h>

#ifndef DT_OSMESA_SONAME
#define DT_OSMESA_SONAME "libOSMesa.so.8"
#endif

/* X(return type, name, parameter list, argument list) for every function the renderer calls.
 * (Keep in step with the renderer's sources: a function missing here is an undefined symbol at link
 * time, never a silent failure.) */
#define GL_FUNCS(X)                                                                                \
    X(OSMesaContext, OSMesaCreateContextExt,                                                       \
      (GLenum format, GLint depthBits, GLint stencilBits, GLint accumBits,                         \
       OSMesaContext sharelist),                                                                   \
      (format, depthBits, stencilBits, accumBits, sharelist))                                      \
    X(void, OSMesaDestroyContext, (OSMesaContext ctx), (ctx))                                      \
    X(GLboolean, OSMesaMakeCurrent,                                                                \
      (OSMesaContext ctx, void *buffer, GLenum type, GLsizei width, GLsizei height),               \
      (ctx, buffer, type, width, height))                                                          \
    X(void, glBegin, (GLenum mode), (mode))                                                        \
    X(void, glBindFramebuffer, (GLenum target, GLuint framebuffer), (target, framebuffer))         \
    X(void, glBindRenderbuffer, (GLenum target, GLuint renderbuffer), (target, renderbuffer))      \
    X(void, glBlendFunc, (GLenum sfactor, GLenum dfactor), (sfactor, dfactor))                     \
    X(GLenum, glCheckFramebufferStatus, (GLenum target), (target))                                 \
    X(void, glClear, (GLbitfield mask), (mask))                                                    \
    X(void, glClearColor, (GLclampf r, GLclampf g, GLclampf b, GLclampf a), (r, g, b, a))          \
    X(void, glColor4f, (GLfloat r, GLfloat g, GLfloat b, GLfloat a), (r, g, b, a))                 \
    X(void, glColorMask, (GLboolean r, GLboolean g, GLboolean b, GLboolean a), (r, g, b, a))       \
    X(void, glDeleteFramebuffers, (GLsizei n, const GLuint *fb), (n, fb))                          \
    X(void, glDeleteRenderbuffers, (GLsizei n, const GLuint *rb), (n, rb))                         \
    X(void, glDisable, (GLenum cap), (cap))                                                        \
    X(void, glDisableClientState, (GLenum cap), (cap))                                             \
    X(void, glDrawArrays, (GLenum mode, GLint first, GLsizei count), (mode, first, count))         \
    X(void, glDrawBuffer, (GLenum mode), (mode))                                                   \
    X(void, glEnable, (GLenum cap), (cap))                                                         \
    X(void, glEnableClientState, (GLenum cap), (cap))                                              \
    X(void, glEnd, (void), ())                                                                     \
    X(void, glFramebufferRenderbuffer,                                                             \
      (GLenum target, GLenum attachment, GLenum rbtarget, GLuint rb),                              \
      (target, attachment, rbtarget, rb))                                                          \
    X(void, glGenFramebuffers, (GLsizei n, GLuint * fb), (n, fb))                                  \
    X(void, glGenRenderbuffers, (GLsizei n, GLuint * rb), (n, rb))                                 \
    X(GLenum, glGetError, (void), ())                                                              \
    X(void, glHint, (GLenum target, GLenum mode), (target, mode))                                  \
    X(void, glLineStipple, (GLint factor, GLushort pattern), (factor, pattern))                    \
    X(void, glLineWidth, (GLfloat width), (width))                                                 \
    X(void, glLoadIdentity, (void), ())                                                            \
    X(void, glMatrixMode, (GLenum mode), (mode))                                                   \
    X(void, glOrtho, (GLdouble l, GLdouble r, GLdouble b, GLdouble t, GLdouble n, GLdouble f),     \
      (l, r, b, t, n, f))                                                                          \
    X(void, glPixelStorei, (GLenum pname, GLint param), (pname, param))                            \
    X(void, glPointSize, (GLfloat size), (size))                                                   \
    X(void, glReadBuffer, (GLenum mode), (mode))                                                   \
    X(void, glReadPixels,                                                                          \
      (GLint x, GLint y, GLsizei w, GLsizei h, GLenum format, GLenum type, GLvoid * pixels),       \
      (x, y, w, h, format, type, pixels))                                                          \
    X(void, glRenderbufferStorage, (GLenum target, GLenum ifmt, GLsizei w, GLsizei h),             \
      (target, ifmt, w, h))                                                                        \
    X(void, glScissor, (GLint x, GLint y, GLsizei w, GLsizei h), (x, y, w, h))                     \
    X(void, glVertex2d, (GLdouble x, GLdouble y), (x, y))                                          \
    X(void, glVertexPointer, (GLint size, GLenum type, GLsizei stride, const GLvoid *ptr),         \
      (size, type, stride, ptr))                                                                   \
    X(void, glViewport, (GLint x, GLint y, GLsizei w, GLsizei h), (x, y, w, h))

#define DECLARE_PTR(ret, name, params, args) ret(GLAPIENTRY *name) params;
static struct { GL_FUNCS(DECLARE_PTR) } fn;
static int loaded; /* every symbol resolved (set once, under pthread_once) */
static pthread_once_t once = PTHREAD_ONCE_INIT;

static void load(void) {
    void *lib = dlopen(DT_OSMESA_SONAME, RTLD_NOW | RTLD_LOCAL);
    if (!lib) return;
    int all = 1;
#define RESOLVE(ret, name, params, args)                                                           \
    {                                                                                              \
        void *p = dlsym(lib, #name);                                                               \
        if (!p) all = 0;                                                                           \
        *(void **)&fn.name = p;                                                                    \
    }
    GL_FUNCS(RESOLVE)
    loaded = all;
}

/* what a function returns when the library is missing, and how its call is returned */
#define ZERO_void
#define ZERO_GLenum 0
#define ZERO_GLboolean 0
#define ZERO_OSMesaContext NULL
#define RETURN_void
#define RETURN_GLenum return
#define RETURN_GLboolean return
#define RETURN_OSMesaContext return
#define FORWARD(ret, name, params, args)                                                           \
    ret GLAPIENTRY name params {                                                                   \
        pthread_once(&once, load);                                                                 \
        if (!loaded) return ZERO_##ret;                                                            \
        RETURN_##ret fn.name args;                                                                 \
    }
GL_FUNCS(FORWARD)
