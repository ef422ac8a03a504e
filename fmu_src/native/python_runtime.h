/* The Python runtime of our FMUs' loader (python_runtime.c): Python's C API as the loader calls
 * it, looked up at run time, and the call that finds or starts the interpreter. */
#ifndef T3NWR_PYTHON_RUNTIME_H
#define T3NWR_PYTHON_RUNTIME_H
#include <stdarg.h>
#include <sys/types.h>

/* ---- Python's C API, looked up at run time (stable ABI functions only: no macros) ---- */
typedef struct PyObjectOpaque PyObject;
#define PYTHON_API(X)                                                                   \
    X(void, Py_IncRef, (PyObject *))                                                    \
    X(void, Py_DecRef, (PyObject *))                                                    \
    X(int, PyGILState_Ensure, (void))                                                   \
    X(void, PyGILState_Release, (int))                                                  \
    X(PyObject *, PyImport_ImportModule, (const char *))                                \
    X(PyObject *, PyObject_GetAttrString, (PyObject *, const char *))                   \
    X(PyObject *, PyObject_CallObject, (PyObject *, PyObject *))                        \
    X(PyObject *, Py_BuildValue, (const char *, ...))                                   \
    X(PyObject *, Py_VaBuildValue, (const char *, va_list))                             \
    X(PyObject *, PyList_New, (ssize_t))                                                \
    X(int, PyList_SetItem, (PyObject *, ssize_t, PyObject *))                           \
    X(int, PyList_SetSlice, (PyObject *, ssize_t, ssize_t, PyObject *))                 \
    X(ssize_t, PySequence_Size, (PyObject *))                                           \
    X(PyObject *, PySequence_GetItem, (PyObject *, ssize_t))                            \
    X(PyObject *, PyLong_FromUnsignedLong, (unsigned long))                             \
    X(long, PyLong_AsLong, (PyObject *))                                                \
    X(double, PyFloat_AsDouble, (PyObject *))                                           \
    X(int, PyObject_IsTrue, (PyObject *))                                               \
    X(const char *, PyUnicode_AsUTF8AndSize, (PyObject *, ssize_t *))                   \
    X(PyObject *, PyBytes_FromStringAndSize, (const char *, ssize_t))                   \
    X(int, PyBytes_AsStringAndSize, (PyObject *, char **, ssize_t *))                   \
    X(PyObject *, PyErr_Occurred, (void))                                               \
    X(void, PyErr_Fetch, (PyObject **, PyObject **, PyObject **))                       \
    X(void, PyErr_NormalizeException, (PyObject **, PyObject **, PyObject **))          \
    X(void, PyErr_Clear, (void))                                                        \
    X(PyObject *, PyObject_Str, (PyObject *))                                           \
    X(int, PySequence_Contains, (PyObject *, PyObject *))                               \
    X(PyObject *, PyUnicode_FromString, (const char *))                                 \
    X(PyObject *, PyFloat_FromDouble, (double))                                         \
    X(PyObject *, PyLong_FromLong, (long))                                              \
    X(PyObject *, PyBool_FromLong, (long))

struct PythonApi {
#define DECLARE(type, name, params) type (*name) params;
    PYTHON_API(DECLARE)
#undef DECLARE
};
extern struct PythonApi py;     /* filled by python_runtime_ready() */

/* 1 once a Python runs in the process (found, or loaded and started) and py is filled; on the
 * first call it does that, once per process.  Else 0, and python_runtime_error() says why. */
int python_runtime_ready(void);
const char *python_runtime_error(void);


#endif
