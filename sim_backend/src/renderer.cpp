#include "renderer.hpp"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#define GL_GLEXT_PROTOTYPES 1
#include <GL/glcorearb.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <string>

#include "scene.hpp"
#include "textures.hpp"

namespace vemx::sim {

namespace {

constexpr const char* kInstallHint =
    "headless rendering needs EGL and the Mesa driver: apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0";

// Faces are flat, so diffuse lighting per vertex equals lighting per fragment and costs far less under
// llvmpipe, where fragment work dominates. The fragment stage only multiplies in the texture, if any.
constexpr const char* kVertexShader = R"(
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec2 a_uv;
uniform mat4 u_model;
uniform mat4 u_view_projection;
uniform vec3 u_color;
uniform vec3 u_light_direction;
uniform float u_ambient;
out vec3 v_shade;
out vec2 v_uv;
void main() {
  vec3 normal = mat3(u_model) * a_normal;  // models only rotate about z and translate
  float diffuse = max(dot(normal, u_light_direction), 0.0);
  v_shade = u_color * (u_ambient + (1.0 - u_ambient) * diffuse);
  v_uv = a_uv;
  gl_Position = u_view_projection * (u_model * vec4(a_position, 1.0));
}
)";

// Grey output is Rec. 601 luma of the shaded colour.
constexpr const char* kFragmentShader = R"(
in vec3 v_shade;
in vec2 v_uv;
#ifdef TEXTURED
uniform sampler2D u_texture;
#endif
out vec4 o_color;
void main() {
#ifdef TEXTURED
  vec3 c = v_shade * texture(u_texture, v_uv).rgb;
#else
  vec3 c = v_shade;
#endif
#ifdef GREY
  o_color = vec4(vec3(dot(c, vec3(0.299, 0.587, 0.114))), 1.0);
#else
  o_color = vec4(c, 1.0);
#endif
}
)";

constexpr float kLightDirection[3] = {0.4489f, 0.2993f, 0.8419f};  // unit vector, from above and aside
constexpr float kAmbient = 0.45f;

std::string egl_error_name(EGLint code) {
  char buffer[16];
  std::snprintf(buffer, sizeof buffer, "0x%04X", unsigned(code));
  return buffer;
}

/// The process-wide EGL display: a hardware device when EGL enumerates one, else Mesa's surfaceless platform.
EGLDisplay open_display() {
  // llvmpipe renders in the calling thread with LP_NUM_THREADS=0: one core per trial, no helper threads.
  setenv("LP_NUM_THREADS", "0", /*overwrite=*/0);

  auto query_devices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
  auto query_device_string = reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(eglGetProcAddress("eglQueryDeviceStringEXT"));
  if (query_devices && query_device_string) {
    EGLDeviceEXT devices[16];
    EGLint count = 0;
    if (query_devices(16, devices, &count)) {
      for (EGLint i = 0; i < count; ++i) {
        const char* extensions = query_device_string(devices[i], EGL_EXTENSIONS);
        if (extensions && std::strstr(extensions, "EGL_MESA_device_software")) continue;
        EGLDisplay display = eglGetPlatformDisplay(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
        if (display != EGL_NO_DISPLAY && eglInitialize(display, nullptr, nullptr)) {
          spdlog::info("camera: EGL device platform (hardware device {})", i);
          return display;
        }
      }
    }
  }
  EGLDisplay display = eglGetPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  if (display == EGL_NO_DISPLAY) throw RenderError(std::string("no EGL surfaceless display: ") + kInstallHint);
  if (!eglInitialize(display, nullptr, nullptr)) throw RenderError("eglInitialize failed (" + egl_error_name(eglGetError()) + "): " + kInstallHint);
  spdlog::debug("camera: EGL surfaceless platform");
  return display;
}

EGLDisplay shared_display() {
  static const EGLDisplay display = open_display();  // a throwing initialiser is retried on the next call
  return display;
}

GLuint compile(GLenum type, const std::string& prelude, const char* source) {
  const GLuint shader = glCreateShader(type);
  const std::string text = "#version 330 core\n" + prelude + source;
  const char* text_ptr = text.c_str();
  glShaderSource(shader, 1, &text_ptr, nullptr);
  glCompileShader(shader);
  GLint ok = 0;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048];
    glGetShaderInfoLog(shader, sizeof log, nullptr, log);
    throw RenderError(std::string("camera shader does not compile: ") + log);
  }
  return shader;
}

struct DrawRange {
  int surface;
  GLint first;
  GLsizei count;
};

/// Concatenates batches into one vertex array and remembers each surface's range.
std::vector<DrawRange> append_batches(const SceneMesh& mesh, std::vector<Vertex>& vertices) {
  std::vector<DrawRange> ranges;
  for (const SurfaceBatch& batch : mesh) {
    if (batch.vertices.empty()) continue;
    ranges.push_back({batch.surface, GLint(vertices.size()), GLsizei(batch.vertices.size())});
    vertices.insert(vertices.end(), batch.vertices.begin(), batch.vertices.end());
  }
  return ranges;
}

GLuint make_vertex_array(const std::vector<Vertex>& vertices, GLuint& buffer) {
  GLuint vao = 0;
  glGenVertexArrays(1, &vao);
  glBindVertexArray(vao);
  glGenBuffers(1, &buffer);
  glBindBuffer(GL_ARRAY_BUFFER, buffer);
  glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(vertices.size() * sizeof(Vertex)), vertices.data(), GL_STATIC_DRAW);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex), reinterpret_cast<void*>(offsetof(Vertex, position)));
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex), reinterpret_cast<void*>(offsetof(Vertex, normal)));
  glEnableVertexAttribArray(2);
  glVertexAttribPointer(2, 2, GL_FLOAT, GL_FALSE, sizeof(Vertex), reinterpret_cast<void*>(offsetof(Vertex, uv)));
  return vao;
}

std::uint64_t name_hash(const std::string& name) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : name) h = (h ^ c) * 1099511628211ull;
  return h;
}

void perspective(float out[16], double hfov, double aspect, double near_m, double far_m) {
  const double fx = 1.0 / std::tan(hfov / 2.0), fy = fx * aspect;  // vertical focal from the horizontal one and the sensor's shape
  std::memset(out, 0, 16 * sizeof(float));
  out[0] = float(fx);
  out[5] = float(fy);
  out[10] = float((far_m + near_m) / (near_m - far_m));
  out[11] = -1.0f;
  out[14] = float(2.0 * far_m * near_m / (near_m - far_m));
}

void look_along(float out[16], double ex, double ey, double ez, double yaw, double pitch_down) {
  // Camera looks along the robot's heading tilted `pitch_down` below the horizon: forward = (cos yaw cos p,
  // sin yaw cos p, -sin p), right = (sin yaw, -cos yaw, 0), up = right x forward, back = -forward; the rows
  // of the view's rotation, then minus the eye in that frame.
  const double cy = std::cos(yaw), sy = std::sin(yaw), cp = std::cos(pitch_down), sp = std::sin(pitch_down);
  const double right[3] = {sy, -cy, 0.0}, up[3] = {cy * sp, sy * sp, cp}, back[3] = {-cy * cp, -sy * cp, sp};
  const double eye[3] = {ex, ey, ez};
  std::memset(out, 0, 16 * sizeof(float));
  for (int k = 0; k < 3; ++k) {
    out[4 * k + 0] = float(right[k]);
    out[4 * k + 1] = float(up[k]);
    out[4 * k + 2] = float(back[k]);
  }
  out[12] = float(-(right[0] * eye[0] + right[1] * eye[1] + right[2] * eye[2]));
  out[13] = float(-(up[0] * eye[0] + up[1] * eye[1] + up[2] * eye[2]));
  out[14] = float(-(back[0] * eye[0] + back[1] * eye[1] + back[2] * eye[2]));
  out[15] = 1.0f;
}

void multiply(const float a[16], const float b[16], float out[16]) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) {
      float s = 0;
      for (int k = 0; k < 4; ++k) s += a[k * 4 + r] * b[c * 4 + k];
      out[c * 4 + r] = s;
    }
}

void planar_model(float out[16], double x, double y, double z, double yaw) {
  const float c = float(std::cos(yaw)), s = float(std::sin(yaw));
  const float m[16] = {c, s, 0, 0, -s, c, 0, 0, 0, 0, 1, 0, float(x), float(y), float(z), 1};
  std::memcpy(out, m, sizeof m);
}

}  // namespace

struct Renderer::Impl {
  const World& world;
  CameraConfig camera;
  std::uint64_t seed;
  std::uint64_t frame_index = 0;

  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  GLuint framebuffer = 0, color_buffer = 0, depth_buffer = 0;
  /// One shader program per pass: plain surfaces, then textured ones (so walls occlude textures early).
  struct Program {
    GLuint id = 0;
    GLint u_model = -1, u_view_projection = -1, u_texture = -1, u_color = -1, u_light = -1, u_ambient = -1;
  };
  Program programs[2];  // [0] plain, [1] textured
  GLuint static_vao = 0, static_vbo = 0, actor_vao = 0, actor_vbo = 0;
  std::vector<DrawRange> solid_ranges, floor_ranges;
  std::vector<std::vector<DrawRange>> actor_ranges;
  struct ActorPlacement {
    double x = 0, y = 0, z = 0, yaw = 0;
  };
  std::vector<ActorPlacement> actor_poses;
  std::vector<GLuint> textures;  // per surface
  std::vector<std::uint8_t> noise_rgba;
  std::vector<std::uint8_t> readback;
  bool has_noise = false;

  Impl(const World& w, const CameraConfig& c, std::uint64_t s) : world(w), camera(c), seed(s) {}

  void make_current() {
    if (eglGetCurrentContext() != context && !eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context))
      throw RenderError("eglMakeCurrent failed (" + egl_error_name(eglGetError()) + ")");
  }

  void create_context() {
    display = shared_display();
    if (!eglBindAPI(EGL_OPENGL_API)) throw RenderError(std::string("EGL has no desktop OpenGL: ") + kInstallHint);
    const EGLint config_attributes[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
    EGLConfig config = nullptr;
    EGLint configs = 0;
    if (!eglChooseConfig(display, config_attributes, &config, 1, &configs) || configs == 0) config = nullptr;
    const EGLint context_attributes[] = {EGL_CONTEXT_MAJOR_VERSION,           3,       EGL_CONTEXT_MINOR_VERSION, 3, EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                         EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
    context = eglCreateContext(display, config, EGL_NO_CONTEXT, context_attributes);
    if (context == EGL_NO_CONTEXT)
      throw RenderError("cannot create an OpenGL 3.3 core context (" + egl_error_name(eglGetError()) + "): " + kInstallHint);
    make_current();
  }

  void create_framebuffer() {
    glGenFramebuffers(1, &framebuffer);
    glBindFramebuffer(GL_FRAMEBUFFER, framebuffer);
    glGenRenderbuffers(1, &color_buffer);
    glBindRenderbuffer(GL_RENDERBUFFER, color_buffer);
    glRenderbufferStorage(GL_RENDERBUFFER, camera.channels == 1 ? GL_R8 : GL_RGBA8, camera.width, camera.height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color_buffer);
    glGenRenderbuffers(1, &depth_buffer);
    glBindRenderbuffer(GL_RENDERBUFFER, depth_buffer);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, camera.width, camera.height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_buffer);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw RenderError("camera framebuffer of " + std::to_string(camera.width) + "x" + std::to_string(camera.height) + " is incomplete");
  }

  void create_programs() {
    const std::string grey = camera.channels == 1 ? "#define GREY 1\n" : "";
    for (int textured = 0; textured < 2; ++textured) {
      const std::string prelude = grey + (textured ? "#define TEXTURED 1\n" : "");
      const GLuint vs = compile(GL_VERTEX_SHADER, "", kVertexShader), fs = compile(GL_FRAGMENT_SHADER, prelude, kFragmentShader);
      Program& program = programs[textured];
      program.id = glCreateProgram();
      glAttachShader(program.id, vs);
      glAttachShader(program.id, fs);
      glLinkProgram(program.id);
      glDeleteShader(vs);
      glDeleteShader(fs);
      GLint ok = 0;
      glGetProgramiv(program.id, GL_LINK_STATUS, &ok);
      if (!ok) throw RenderError("camera shader program does not link");
      program.u_model = glGetUniformLocation(program.id, "u_model");
      program.u_view_projection = glGetUniformLocation(program.id, "u_view_projection");
      program.u_texture = glGetUniformLocation(program.id, "u_texture");
      program.u_color = glGetUniformLocation(program.id, "u_color");
      program.u_light = glGetUniformLocation(program.id, "u_light_direction");
      program.u_ambient = glGetUniformLocation(program.id, "u_ambient");
    }
  }

  void create_textures() {
    for (const Surface& surface : world.surfaces) {
      GLuint texture = 0;
      glGenTextures(1, &texture);
      glBindTexture(GL_TEXTURE_2D, texture);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
      if (surface.texture == TextureKind::noise) {
        has_noise = true;
        make_noise_frame(seed, 0, noise_rgba);
        glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, kNoiseTextureSize, kNoiseTextureSize, 0, GL_RGBA, GL_UNSIGNED_BYTE, noise_rgba.data());
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
      } else {
        // Textures depend on the surface's name only, so a world looks the same whatever the trial's seed.
        const auto texels = make_texture(surface.texture, name_hash(surface.name));
        glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, kTextureSize, kTextureSize, 0, GL_RGBA, GL_UNSIGNED_BYTE, texels.data());
        glGenerateMipmap(GL_TEXTURE_2D);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_NEAREST);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
      }
      textures.push_back(texture);
    }
  }

  void create_geometry() {
    std::vector<Vertex> vertices;
    solid_ranges = append_batches(build_static_solids(world), vertices);
    floor_ranges = append_batches(build_floor(world), vertices);
    static_vao = make_vertex_array(vertices, static_vbo);

    std::vector<Vertex> actor_vertices;
    for (const Actor& actor : world.actors) {
      actor_ranges.push_back(append_batches(build_actor(world, actor), actor_vertices));
      actor_poses.push_back({actor.path.front().x, actor.path.front().y, 0.0, 0.0});
    }
    if (!actor_vertices.empty()) actor_vao = make_vertex_array(actor_vertices, actor_vbo);
  }

  /// Draws the ranges whose surfaces belong to this pass (textured or not).
  void draw(const Program& program, bool textured, const std::vector<DrawRange>& ranges) {
    for (const DrawRange& range : ranges) {
      const Surface& surface = world.surfaces[std::size_t(range.surface)];
      if ((surface.texture != TextureKind::plain) != textured) continue;
      if (textured) glBindTexture(GL_TEXTURE_2D, textures[std::size_t(range.surface)]);
      glUniform3f(program.u_color, surface.color[0], surface.color[1], surface.color[2]);
      glDrawArrays(GL_TRIANGLES, range.first, range.count);
    }
  }

  void release() {
    if (context == EGL_NO_CONTEXT) return;
    make_current();
    glDeleteTextures(GLsizei(textures.size()), textures.data());
    glDeleteBuffers(1, &static_vbo);
    glDeleteVertexArrays(1, &static_vao);
    if (actor_vao) {
      glDeleteBuffers(1, &actor_vbo);
      glDeleteVertexArrays(1, &actor_vao);
    }
    for (const Program& program : programs) glDeleteProgram(program.id);
    glDeleteRenderbuffers(1, &color_buffer);
    glDeleteRenderbuffers(1, &depth_buffer);
    glDeleteFramebuffers(1, &framebuffer);
    eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(display, context);
    context = EGL_NO_CONTEXT;
  }
};

Renderer::Renderer(const World& world, const CameraConfig& camera, std::uint64_t seed) : impl_(std::make_unique<Impl>(world, camera, seed)) {
  if (camera.width < 1 || camera.height < 1 || camera.width > 4096 || camera.height > 4096)
    throw RenderError("camera size must be between 1x1 and 4096x4096");
  if (camera.channels != 1 && camera.channels != 3) throw RenderError("camera channels must be 1 (grey) or 3 (RGB)");
  try {
    impl_->create_context();
    impl_->create_framebuffer();
    impl_->create_programs();
    impl_->create_textures();
    impl_->create_geometry();
  } catch (...) {
    impl_->release();
    throw;
  }
}

Renderer::~Renderer() { impl_->release(); }

void Renderer::set_actor_pose(std::size_t actor, Vec2 position, double yaw_rad, double lift_m) {
  impl_->actor_poses.at(actor) = {position.x, position.y, lift_m, yaw_rad};
}

void Renderer::render(const robot::Pose2& pose, robot::Image& out) {
  Impl& r = *impl_;
  const CameraConfig& cam = r.camera;
  r.make_current();
  glBindFramebuffer(GL_FRAMEBUFFER, r.framebuffer);
  glViewport(0, 0, cam.width, cam.height);
  glEnable(GL_DEPTH_TEST);
  glEnable(GL_CULL_FACE);
  glClearColor(r.world.sky_color[0], r.world.sky_color[1], r.world.sky_color[2], 1.0f);
  if (cam.channels == 1) {
    const auto& s = r.world.sky_color;
    const float luma = 0.299f * s[0] + 0.587f * s[1] + 0.114f * s[2];
    glClearColor(luma, luma, luma, 1.0f);
  }
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);

  if (r.has_noise) {
    make_noise_frame(r.seed, r.frame_index, r.noise_rgba);
    for (std::size_t i = 0; i < r.world.surfaces.size(); ++i) {
      if (r.world.surfaces[i].texture != TextureKind::noise) continue;
      glBindTexture(GL_TEXTURE_2D, r.textures[i]);
      glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, kNoiseTextureSize, kNoiseTextureSize, GL_RGBA, GL_UNSIGNED_BYTE, r.noise_rgba.data());
    }
  }
  ++r.frame_index;

  float projection[16], view[16], view_projection[16], identity[16], model[16];
  perspective(projection, cam.hfov_rad, cam.sensor_aspect > 0 ? cam.sensor_aspect : double(cam.width) / double(cam.height), cam.near_m, cam.far_m);
  const double ex = pose.x_m + cam.mount_forward_m * std::cos(pose.yaw_rad);
  const double ey = pose.y_m + cam.mount_forward_m * std::sin(pose.yaw_rad);
  look_along(view, ex, ey, cam.mount_height_m, pose.yaw_rad, cam.pitch_rad);
  multiply(projection, view, view_projection);
  planar_model(identity, 0, 0, 0, 0);

  glActiveTexture(GL_TEXTURE0);
  for (int textured = 0; textured < 2; ++textured) {
    const Impl::Program& program = r.programs[textured];
    glUseProgram(program.id);
    if (textured) glUniform1i(program.u_texture, 0);
    glUniform3fv(program.u_light, 1, kLightDirection);
    glUniform1f(program.u_ambient, kAmbient);
    glUniformMatrix4fv(program.u_view_projection, 1, GL_FALSE, view_projection);
    glUniformMatrix4fv(program.u_model, 1, GL_FALSE, identity);
    glBindVertexArray(r.static_vao);
    r.draw(program, textured, r.solid_ranges);
    if (r.actor_vao) {
      glBindVertexArray(r.actor_vao);
      for (std::size_t i = 0; i < r.actor_ranges.size(); ++i) {
        const auto& p = r.actor_poses[i];
        planar_model(model, p.x, p.y, p.z, p.yaw);
        glUniformMatrix4fv(program.u_model, 1, GL_FALSE, model);
        r.draw(program, textured, r.actor_ranges[i]);
      }
      glUniformMatrix4fv(program.u_model, 1, GL_FALSE, identity);
      glBindVertexArray(r.static_vao);
    }
    // The floor last: where walls and objects already cover it, the depth test rejects it before shading.
    r.draw(program, textured, r.floor_ranges);
  }

  // Read back and flip: GL's first row is the bottom one, images start at the top.
  const int rgba_channels = cam.channels == 1 ? 1 : 4;
  r.readback.resize(std::size_t(cam.width) * std::size_t(cam.height) * std::size_t(rgba_channels));
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, cam.width, cam.height, cam.channels == 1 ? GL_RED : GL_RGBA, GL_UNSIGNED_BYTE, r.readback.data());

  out.width = cam.width;
  out.height = cam.height;
  out.channels = cam.channels;
  out.pixels.resize(out.size_bytes());
  const std::size_t row_out = std::size_t(cam.width) * std::size_t(cam.channels);
  const std::size_t row_in = std::size_t(cam.width) * std::size_t(rgba_channels);
  for (int y = 0; y < cam.height; ++y) {
    const std::uint8_t* src = r.readback.data() + std::size_t(cam.height - 1 - y) * row_in;
    std::uint8_t* dst = out.pixels.data() + std::size_t(y) * row_out;
    if (cam.channels == 1) {
      std::memcpy(dst, src, row_out);
    } else {
      for (int x = 0; x < cam.width; ++x) std::memcpy(dst + 3 * x, src + 4 * x, 3);
    }
  }
}

}  // namespace vemx::sim
