// rw_cv_shim.hpp - what the two halves of the OpenCV shim share: the
// product's (rw_cv.cpp, which defines all of this) and the tools'
// (rw_cv_tools.cpp). C++ only, not for the shim's callers.
#ifndef RW_CV_SHIM_HPP
#define RW_CV_SHIM_HPP

namespace rw_cv_shim
{

// The message of the last failed rw_cv_* call in this thread (rw_cv_last_error()).
extern thread_local char g_last_error[768];

// Record the message (flattened to one line) for rw_cv_last_error() and return rc.
int fail(int rc, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

// Called inside a catch (...): turn the exception in flight into a code and
// a message for rw_cv_last_error() (the Lippincott idiom: one catch list for
// all the shim functions).
int current_exception_code(const char *label);

// Route FFmpeg's log through rw_log (again after every open: see rw_cv.cpp).
void install_av_log();

// Lower OpenCV's console logging to errors only, unless OPENCV_LOG_LEVEL is set (once).
void quiet_opencv_logs();

} // namespace rw_cv_shim

#endif
