#include <prenav/render/egl_context.hpp>

#include <epoxy/egl.h>
#include <epoxy/gl.h>
#include <fmt/format.h>

#include <algorithm>
#include <cstdlib>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace prenav::render {

namespace {

bool has_word(const char* list, const std::string& word) {
  if (list == nullptr) return false;
  std::istringstream in(list);
  std::string w;
  while (in >> w) {
    if (w == word) return true;
  }
  return false;
}

std::string call_message(const std::string& call, int code, const std::string& detail) {
  std::string m =
      fmt::format("EGL call {} failed: EGL error 0x{:04X} ({})", call, code, egl_error_name(code));
  if (!detail.empty()) m += ": " + detail;
  return m;
}

}  // namespace

EglError::EglError(const std::string& call, int egl_error, const std::string& detail)
    : std::runtime_error(call_message(call, egl_error, detail)),
      call_(call),
      egl_error_(egl_error) {}

const char* egl_error_name(int code) {
  switch (code) {
    case EGL_SUCCESS:
      return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED:
      return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS:
      return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC:
      return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE:
      return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG:
      return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT:
      return "EGL_BAD_CONTEXT";
    case EGL_BAD_CURRENT_SURFACE:
      return "EGL_BAD_CURRENT_SURFACE";
    case EGL_BAD_DISPLAY:
      return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH:
      return "EGL_BAD_MATCH";
    case EGL_BAD_NATIVE_PIXMAP:
      return "EGL_BAD_NATIVE_PIXMAP";
    case EGL_BAD_NATIVE_WINDOW:
      return "EGL_BAD_NATIVE_WINDOW";
    case EGL_BAD_PARAMETER:
      return "EGL_BAD_PARAMETER";
    case EGL_BAD_SURFACE:
      return "EGL_BAD_SURFACE";
    case EGL_CONTEXT_LOST:
      return "EGL_CONTEXT_LOST";
    default:
      return "unknown";
  }
}

EglPlatform egl_platform_from_string(const std::string& word) {
  return io::parse_name(kEglPlatformNames, word, "EGL platform");
}

const char* to_string(EglPlatform platform) { return io::name_of(kEglPlatformNames, platform); }

// One initialised EGLDisplay shared by every context on it: eglInitialize is reference-free in
// EGL, so eglTerminate must wait for the last user.
struct EglContext::Display {
  EGLDisplay dpy = EGL_NO_DISPLAY;
  EglPlatform platform = EglPlatform::Auto;
  std::string name;
  ~Display() {
    if (dpy != EGL_NO_DISPLAY) eglTerminate(dpy);
  }
};

namespace {

struct Candidate {
  EglPlatform platform;
  EGLDeviceEXT device;  // nullptr for surfaceless
  std::string name;
};

std::mutex g_display_mutex;
std::map<std::pair<int, void*>, std::weak_ptr<EglContext::Display>>& display_registry() {
  static std::map<std::pair<int, void*>, std::weak_ptr<EglContext::Display>> registry;
  return registry;
}

std::vector<Candidate> candidates(EglPlatform requested, const char* client_ext) {
  const bool platform_base = has_word(client_ext, "EGL_EXT_platform_base");
  const bool surfaceless = platform_base && has_word(client_ext, "EGL_MESA_platform_surfaceless");
  const bool device_platform = platform_base && has_word(client_ext, "EGL_EXT_platform_device") &&
                               (has_word(client_ext, "EGL_EXT_device_enumeration") ||
                                has_word(client_ext, "EGL_EXT_device_base"));
  std::vector<Candidate> hardware, software;
  if (device_platform && requested != EglPlatform::Surfaceless) {
    EGLint n = 0;
    if (eglQueryDevicesEXT(0, nullptr, &n) != EGL_TRUE) {
      throw EglError("eglQueryDevicesEXT", eglGetError());
    }
    std::vector<EGLDeviceEXT> devices(static_cast<std::size_t>(n));
    if (n > 0 && eglQueryDevicesEXT(n, devices.data(), &n) != EGL_TRUE) {
      throw EglError("eglQueryDevicesEXT", eglGetError());
    }
    const bool query =
        has_word(client_ext, "EGL_EXT_device_query") || has_word(client_ext, "EGL_EXT_device_base");
    for (EGLint i = 0; i < n; ++i) {
      const char* ext = query ? eglQueryDeviceStringEXT(devices[i], EGL_EXTENSIONS) : nullptr;
      std::string name = fmt::format("device {}", i);
      if (query && has_word(ext, "EGL_EXT_device_drm")) {
        const char* file = eglQueryDeviceStringEXT(devices[i], EGL_DRM_DEVICE_FILE_EXT);
        if (file != nullptr) name += fmt::format(" ({})", file);
      }
      if (has_word(ext, "EGL_MESA_device_software")) {
        software.push_back({EglPlatform::Device, devices[i], name + " (software)"});
      } else {
        hardware.push_back({EglPlatform::Device, devices[i], name});
      }
    }
  }
  std::vector<Candidate> out(hardware.begin(), hardware.end());
  if (surfaceless && requested != EglPlatform::Device) {
    out.push_back({EglPlatform::Surfaceless, nullptr, "surfaceless"});
  }
  out.insert(out.end(), software.begin(), software.end());
  return out;
}

std::shared_ptr<EglContext::Display> open_display(const Candidate& c) {
  std::lock_guard<std::mutex> lock(g_display_mutex);
  const auto key = std::make_pair(static_cast<int>(c.platform), static_cast<void*>(c.device));
  if (auto existing = display_registry()[key].lock()) return existing;
  EGLDisplay dpy = EGL_NO_DISPLAY;
  std::string call;
  if (c.platform == EglPlatform::Surfaceless) {
    call = "eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA)";
    dpy = eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  } else {
    call = "eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT, " + c.name + ")";
    dpy = eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT, c.device, nullptr);
  }
  if (dpy == EGL_NO_DISPLAY) throw EglError(call, eglGetError());
  EGLint major = 0, minor = 0;
  if (eglInitialize(dpy, &major, &minor) != EGL_TRUE) {
    throw EglError("eglInitialize(" + c.name + ")", eglGetError());
  }
  auto d = std::make_shared<EglContext::Display>();
  d->dpy = dpy;
  d->platform = c.platform;
  d->name = c.name;
  display_registry()[key] = d;
  return d;
}

}  // namespace

EglContext::EglContext(EglPlatform platform) {
  const char* client_ext = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (client_ext == nullptr) {
    throw EglError("eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS)", eglGetError(),
                   "no EGL client extensions (is an EGL vendor library installed?)");
  }
  const std::vector<Candidate> options = candidates(platform, client_ext);
  if (options.empty()) {
    // Nothing headless to ask for: let the default display report why.
    EGLDisplay dpy = eglGetDisplay(EGL_DEFAULT_DISPLAY);
    const EGLint code = eglGetError();
    throw EglError(dpy == EGL_NO_DISPLAY ? "eglGetDisplay(EGL_DEFAULT_DISPLAY)"
                                         : "eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS)",
                   dpy == EGL_NO_DISPLAY ? code : EGL_BAD_DISPLAY,
                   fmt::format("no headless EGL platform for '{}': client extensions \"{}\" "
                               "lack EGL_MESA_platform_surfaceless and EGL_EXT_platform_device "
                               "with a usable device",
                               to_string(platform), client_ext));
  }
  // Try the candidates in order; report the first failure if none works.
  std::unique_ptr<EglError> first_error;
  for (const Candidate& c : options) {
    try {
      display_ = open_display(c);
      break;
    } catch (const EglError& e) {
      if (!first_error) first_error = std::make_unique<EglError>(e);
    }
  }
  if (!display_) throw *first_error;
  platform_ = display_->platform;
  EGLDisplay dpy = display_->dpy;

  if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) {
    throw EglError("eglBindAPI(EGL_OPENGL_API)", eglGetError());
  }
  const char* dpy_ext = eglQueryString(dpy, EGL_EXTENSIONS);
  EGLConfig config = nullptr;  // EGL_NO_CONFIG_KHR
  if (!has_word(dpy_ext, "EGL_KHR_no_config_context")) {
    const EGLint attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
    EGLint n = 0;
    if (eglChooseConfig(dpy, attribs, &config, 1, &n) != EGL_TRUE || n < 1) {
      const EGLint code = eglGetError();
      throw EglError("eglChooseConfig(EGL_OPENGL_BIT)",
                     n < 1 && code == EGL_SUCCESS ? EGL_BAD_CONFIG : code,
                     "no OpenGL-capable config");
    }
  }
  EGLint code = EGL_SUCCESS;
  for (const auto& [major, minor] : {std::pair{4, 5}, std::pair{3, 3}}) {
    const EGLint attribs[] = {EGL_CONTEXT_MAJOR_VERSION,
                              major,
                              EGL_CONTEXT_MINOR_VERSION,
                              minor,
                              EGL_CONTEXT_OPENGL_PROFILE_MASK,
                              EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                              EGL_NONE};
    EGLContext ctx = eglCreateContext(dpy, config, EGL_NO_CONTEXT, attribs);
    if (ctx != EGL_NO_CONTEXT) {
      context_ = ctx;
      gl_version_ = 10 * major + minor;
      break;
    }
    code = eglGetError();
  }
  if (context_ == nullptr) {
    throw EglError("eglCreateContext(OpenGL 3.3 core)", code,
                   "neither an OpenGL 4.5 nor a 3.3 core context on " + display_->name);
  }
  if (!has_word(dpy_ext, "EGL_KHR_surfaceless_context")) {
    eglDestroyContext(dpy, context_);
    throw EglError("eglMakeCurrent(EGL_NO_SURFACE)", EGL_BAD_MATCH,
                   "the display lacks EGL_KHR_surfaceless_context");
  }
  if (eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, context_) != EGL_TRUE) {
    code = eglGetError();
    eglDestroyContext(dpy, context_);
    throw EglError("eglMakeCurrent(EGL_NO_SURFACE)", code);
  }
  const auto* renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  const auto* version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  description_ = fmt::format("{}: {}, OpenGL {}", display_->name, renderer ? renderer : "?",
                             version ? version : "?");
}

EglContext::~EglContext() {
  if (context_ != nullptr) {
    if (eglGetCurrentContext() == context_) {
      eglMakeCurrent(display_->dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    }
    eglDestroyContext(display_->dpy, context_);
  }
  std::lock_guard<std::mutex> lock(g_display_mutex);
  display_.reset();  // the last context on a display terminates it
}

void EglContext::make_current() const {
  if (eglGetCurrentContext() == context_) return;
  if (eglMakeCurrent(display_->dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, context_) != EGL_TRUE) {
    throw EglError("eglMakeCurrent", eglGetError());
  }
}

bool set_software_raster_threads(int threads) {
  if (std::getenv("LP_NUM_THREADS") != nullptr) return false;
  return setenv("LP_NUM_THREADS", std::to_string(std::max(0, threads)).c_str(), 0) == 0;
}

}  // namespace prenav::render
