// OSMesa rasteriser: GL 3.3 core, one framebuffer object with three colour attachments
// (RGBA8 colour, R32F camera z, R16UI instance id) and a 32-bit float depth buffer.
#include "sim/gl_rasterizer.h"

#define GL_GLEXT_PROTOTYPES 1
#include <GL/osmesa.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "models/model_io.h"
#include "models/procedural.h"

namespace testbed {
namespace {

constexpr int kMaxLights = 16;
// Same as the ray caster's (renderer.cc) so both draw the same support plane.
constexpr int kSupportTextureSize = 512;
constexpr std::uint64_t kSupportTextureSeed = 0x5u;

const char* kVertexShader = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec2 a_uv;
layout(location = 3) in vec3 a_color;
uniform mat4 u_cam_from_obj;
uniform mat4 u_proj;
out vec3 v_pos_cam;
out vec3 v_pos_obj;
out vec3 v_normal_cam;
out vec2 v_uv;
out vec3 v_color;
void main() {
  vec4 p = u_cam_from_obj * vec4(a_pos, 1.0);
  v_pos_cam = p.xyz;
  v_pos_obj = a_pos;
  v_normal_cam = mat3(u_cam_from_obj) * a_normal;
  v_uv = a_uv;
  v_color = a_color;
  gl_Position = u_proj * p;
}
)";

const char* kFragmentShader = R"(#version 330 core
in vec3 v_pos_cam;
in vec3 v_pos_obj;
in vec3 v_normal_cam;
in vec2 v_uv;
in vec3 v_color;
uniform uint u_id;
uniform vec3 u_base_color;
uniform int u_use_texture;
uniform sampler2D u_tex;
uniform int u_use_vcolor;
uniform float u_plane_uv_scale;  // > 0: uv = object xy / this (support plane, metres)
uniform int u_flat;  // mesh without normals: geometric (flat) normal
uniform float u_ambient;
uniform int u_num_lights;
uniform int u_light_type[16];    // 0 directional, 1 point
uniform vec3 u_light_vec[16];    // camera frame: unit vector towards the light, or position
uniform float u_depth_far;       // gl_FragDepth = z / u_depth_far (linear, float buffer)
uniform float u_light_intensity[16];
layout(location = 0) out vec4 o_color;
layout(location = 1) out float o_z;
layout(location = 2) out uint o_id;
void main() {
  vec3 albedo = u_base_color;
  vec2 uv = u_plane_uv_scale > 0.0 ? v_pos_obj.xy / u_plane_uv_scale : v_uv;
  // Texture rows were uploaded top row first (GL t = 0 is the image's row 0, v = 1).
  if (u_use_texture != 0) albedo *= texture(u_tex, vec2(uv.x, 1.0 - uv.y)).rgb;
  if (u_use_vcolor != 0) albedo *= v_color;
  vec3 n = v_normal_cam;
  if (u_flat != 0 || length(n) < 1e-12) n = cross(dFdx(v_pos_cam), dFdy(v_pos_cam));
  n = normalize(n);
  if (dot(n, v_pos_cam) > 0.0) n = -n;  // two-sided: face the camera
  float shade = u_ambient;
  for (int i = 0; i < u_num_lights; ++i) {
    vec3 l = u_light_type[i] == 0 ? u_light_vec[i] : normalize(u_light_vec[i] - v_pos_cam);
    shade += u_light_intensity[i] * max(0.0, dot(n, l));
  }
  o_color = vec4(clamp(albedo * shade, 0.0, 1.0), 1.0);
  o_z = v_pos_cam.z;
  o_id = u_id;
  gl_FragDepth = v_pos_cam.z / u_depth_far;
}
)";

struct Vertex {
  float pos[3];
  float normal[3];
  float uv[2];
  float color[3];
};

struct DrawRange {
  int material = 0;
  GLsizei first = 0;  // index offset
  GLsizei count = 0;
};

struct GpuModel {
  GLuint vao = 0, vbo = 0, ibo = 0;
  bool has_colors = false;
  bool flat = false;  // no vertex normals: shade with the geometric normal
  std::vector<DrawRange> ranges;
  std::vector<Material> materials;
  std::vector<GLuint> textures;  // per material, 0 = none
};

std::string GlErrorString(GLenum e) {
  switch (e) {
    case GL_INVALID_ENUM: return "GL_INVALID_ENUM";
    case GL_INVALID_VALUE: return "GL_INVALID_VALUE";
    case GL_INVALID_OPERATION: return "GL_INVALID_OPERATION";
    case GL_OUT_OF_MEMORY: return "GL_OUT_OF_MEMORY";
    case GL_INVALID_FRAMEBUFFER_OPERATION: return "GL_INVALID_FRAMEBUFFER_OPERATION";
    default: return "GL error " + std::to_string(e);
  }
}

void CheckGl(const char* where) {
  const GLenum e = glGetError();
  if (e != GL_NO_ERROR) {
    throw std::runtime_error(std::string("GlRasterizer: ") + where + ": " + GlErrorString(e));
  }
}

GLuint CompileShader(GLenum type, const char* source) {
  GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &source, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[4096];
    glGetShaderInfoLog(s, sizeof(log), nullptr, log);
    glDeleteShader(s);
    throw std::runtime_error(std::string("GlRasterizer: shader compilation failed: ") + log);
  }
  return s;
}

// OpenCV intrinsics -> clip space. Image row v maps to framebuffer row v (no y flip on
// read-back: the projection itself puts image row 0 at framebuffer row 0), pixel
// (u, v) centre at image coordinates (u, v).
Eigen::Matrix4f ProjectionFromIntrinsics(const CameraIntrinsics& in, double near_m,
                                         double far_m) {
  const double w = in.width, h = in.height;
  Eigen::Matrix4d p = Eigen::Matrix4d::Zero();
  p(0, 0) = 2.0 * in.fx / w;
  p(0, 2) = 2.0 * (in.cx + 0.5) / w - 1.0;
  p(1, 1) = 2.0 * in.fy / h;
  p(1, 2) = 2.0 * (in.cy + 0.5) / h - 1.0;
  p(2, 2) = (far_m + near_m) / (far_m - near_m);
  p(2, 3) = -2.0 * far_m * near_m / (far_m - near_m);
  p(3, 2) = 1.0;
  return p.cast<float>();
}

}  // namespace

struct GlRasterizer::Impl {
  const ModelLibrary& library;
  std::mutex mutex;
  OSMesaContext context = nullptr;
  std::vector<unsigned char> dummy_buffer = std::vector<unsigned char>(4 * 4 * 4, 0);
  GLuint program = 0;
  GLuint fbo = 0, rb_color = 0, rb_z = 0, rb_id = 0, rb_depth = 0;
  int fb_width = 0, fb_height = 0;
  std::map<int, GpuModel> models;
  GpuModel plane;  // support plane quad, positions rewritten per render
  std::string version;
  // Uniform locations.
  GLint u_cam_from_obj = -1, u_proj = -1, u_id = -1, u_base_color = -1, u_use_texture = -1,
        u_tex = -1, u_use_vcolor = -1, u_plane_uv_scale = -1, u_flat = -1, u_ambient = -1,
        u_num_lights = -1, u_light_type = -1, u_light_vec = -1, u_light_intensity = -1,
        u_depth_far = -1;
  std::map<std::string, GLuint> support_textures;  // by SupportPlane::texture

  explicit Impl(const ModelLibrary& lib) : library(lib) {}

  void MakeCurrent() {
    if (!OSMesaMakeCurrent(context, dummy_buffer.data(), GL_UNSIGNED_BYTE, 4, 4)) {
      throw std::runtime_error("GlRasterizer: OSMesaMakeCurrent failed");
    }
  }
  static void Release() { OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0); }

  void Init() {
    const int attribs[] = {OSMESA_FORMAT, OSMESA_RGBA,
                           OSMESA_DEPTH_BITS, 0,
                           OSMESA_STENCIL_BITS, 0,
                           OSMESA_PROFILE, OSMESA_CORE_PROFILE,
                           OSMESA_CONTEXT_MAJOR_VERSION, 3,
                           OSMESA_CONTEXT_MINOR_VERSION, 3,
                           0};
    context = OSMesaCreateContextAttribs(attribs, nullptr);
    if (!context) {
      throw std::runtime_error(
          "GlRasterizer: OSMesaCreateContextAttribs (GL 3.3 core) failed");
    }
    MakeCurrent();
    const GLubyte* v = glGetString(GL_VERSION);
    version = v ? reinterpret_cast<const char*>(v) : "";
    GLuint vs = CompileShader(GL_VERTEX_SHADER, kVertexShader);
    GLuint fs = CompileShader(GL_FRAGMENT_SHADER, kFragmentShader);
    program = glCreateProgram();
    glAttachShader(program, vs);
    glAttachShader(program, fs);
    glLinkProgram(program);
    glDeleteShader(vs);
    glDeleteShader(fs);
    GLint ok = 0;
    glGetProgramiv(program, GL_LINK_STATUS, &ok);
    if (!ok) {
      char log[4096];
      glGetProgramInfoLog(program, sizeof(log), nullptr, log);
      throw std::runtime_error(std::string("GlRasterizer: program link failed: ") + log);
    }
    u_cam_from_obj = glGetUniformLocation(program, "u_cam_from_obj");
    u_proj = glGetUniformLocation(program, "u_proj");
    u_id = glGetUniformLocation(program, "u_id");
    u_base_color = glGetUniformLocation(program, "u_base_color");
    u_use_texture = glGetUniformLocation(program, "u_use_texture");
    u_tex = glGetUniformLocation(program, "u_tex");
    u_use_vcolor = glGetUniformLocation(program, "u_use_vcolor");
    u_plane_uv_scale = glGetUniformLocation(program, "u_plane_uv_scale");
    u_flat = glGetUniformLocation(program, "u_flat");
    u_depth_far = glGetUniformLocation(program, "u_depth_far");
    u_ambient = glGetUniformLocation(program, "u_ambient");
    u_num_lights = glGetUniformLocation(program, "u_num_lights");
    u_light_type = glGetUniformLocation(program, "u_light_type");
    u_light_vec = glGetUniformLocation(program, "u_light_vec");
    u_light_intensity = glGetUniformLocation(program, "u_light_intensity");

    Mesh quad;
    quad.positions = {{-0.5f, -0.5f, 0}, {0.5f, -0.5f, 0}, {0.5f, 0.5f, 0}, {-0.5f, 0.5f, 0}};
    quad.normals.assign(4, Eigen::Vector3f::UnitZ());
    quad.triangles = {{0, 1, 2}, {0, 2, 3}};
    quad.materials.resize(1);
    plane = Upload(quad);
    CheckGl("initialisation");
    Release();
  }

  GpuModel Upload(const Mesh& mesh_in) {
    const Mesh* mesh = &mesh_in;
    const std::size_t n = mesh->positions.size();
    const bool has_normals = mesh->normals.size() == n && n > 0;
    const bool has_uvs = mesh->uvs.size() == n;
    const bool has_colors = mesh->colors.size() == n;
    std::vector<Vertex> verts(n);
    for (std::size_t i = 0; i < n; ++i) {
      Vertex& v = verts[i];
      for (int k = 0; k < 3; ++k) {
        v.pos[k] = mesh->positions[i][k];
        v.normal[k] = has_normals ? mesh->normals[i][k] : 0.0f;
        v.color[k] = has_colors ? mesh->colors[i][k] : 1.0f;
      }
      v.uv[0] = has_uvs ? mesh->uvs[i].x() : 0.0f;
      v.uv[1] = has_uvs ? mesh->uvs[i].y() : 0.0f;
    }
    GpuModel g;
    g.has_colors = has_colors;
    g.flat = !has_normals;
    g.materials = mesh->materials;
    if (g.materials.empty()) g.materials.resize(1);
    const int num_materials = static_cast<int>(g.materials.size());
    // Triangles grouped by material (stable: file order within a material).
    std::vector<std::vector<std::uint32_t>> by_material(num_materials);
    for (std::size_t f = 0; f < mesh->triangles.size(); ++f) {
      int m = mesh->MaterialOf(f);
      if (m < 0 || m >= num_materials) m = 0;
      for (int k = 0; k < 3; ++k) {
        by_material[m].push_back(static_cast<std::uint32_t>(mesh->triangles[f][k]));
      }
    }
    std::vector<std::uint32_t> indices;
    for (int m = 0; m < num_materials; ++m) {
      if (by_material[m].empty()) continue;
      DrawRange r;
      r.material = m;
      r.first = static_cast<GLsizei>(indices.size());
      r.count = static_cast<GLsizei>(by_material[m].size());
      indices.insert(indices.end(), by_material[m].begin(), by_material[m].end());
      g.ranges.push_back(r);
    }
    glGenVertexArrays(1, &g.vao);
    glBindVertexArray(g.vao);
    glGenBuffers(1, &g.vbo);
    glBindBuffer(GL_ARRAY_BUFFER, g.vbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(verts.size() * sizeof(Vertex)),
                 verts.data(), GL_STATIC_DRAW);
    glGenBuffers(1, &g.ibo);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.ibo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER,
                 static_cast<GLsizeiptr>(indices.size() * sizeof(std::uint32_t)),
                 indices.data(), GL_STATIC_DRAW);
    const auto attrib = [](GLuint loc, int size, std::size_t offset) {
      glEnableVertexAttribArray(loc);
      glVertexAttribPointer(loc, size, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                            reinterpret_cast<const void*>(offset));
    };
    attrib(0, 3, offsetof(Vertex, pos));
    attrib(1, 3, offsetof(Vertex, normal));
    attrib(2, 2, offsetof(Vertex, uv));
    attrib(3, 3, offsetof(Vertex, color));
    glBindVertexArray(0);

    g.textures.assign(g.materials.size(), 0);
    std::map<const Texture*, GLuint> uploaded;
    for (std::size_t m = 0; m < g.materials.size(); ++m) {
      const Texture* t = g.materials[m].texture.get();
      if (!t || t->empty() || !has_uvs) continue;
      if (t->rgb.size() < static_cast<std::size_t>(t->width) * t->height * 3) continue;
      auto it = uploaded.find(t);
      if (it != uploaded.end()) {
        g.textures[m] = it->second;
        continue;
      }
      const GLuint tex = UploadTexture(*t);
      uploaded[t] = tex;
      g.textures[m] = tex;
    }
    CheckGl("mesh upload");
    return g;
  }

  void Free(GpuModel& g) {
    std::vector<GLuint> tex;
    for (GLuint t : g.textures)
      if (t && std::find(tex.begin(), tex.end(), t) == tex.end()) tex.push_back(t);
    if (!tex.empty()) glDeleteTextures(static_cast<GLsizei>(tex.size()), tex.data());
    if (g.vbo) glDeleteBuffers(1, &g.vbo);
    if (g.ibo) glDeleteBuffers(1, &g.ibo);
    if (g.vao) glDeleteVertexArrays(1, &g.vao);
    g = GpuModel{};
  }

  GLuint UploadTexture(const Texture& t) {
    GLuint tex = 0;
    glGenTextures(1, &tex);
    glBindTexture(GL_TEXTURE_2D, tex);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    // Row 0 of the texture (v = 1) becomes GL t = 0; the shader samples t = 1 - v, which
    // with GL_LINEAR matches Texture::Sample (texel centres at (i + 0.5) / size, wrap).
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, t.width, t.height, 0, GL_RGB, GL_UNSIGNED_BYTE,
                 t.rgb.data());
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
    return tex;
  }

  // The ray caster's support textures: a procedural kind (512 px, seed 5) or an image.
  GLuint SupportTexture(const std::string& name) {
    auto it = support_textures.find(name);
    if (it != support_textures.end()) return it->second;
    const Texture t = NamedTexture(name, kSupportTextureSize, kSupportTextureSeed);
    GLuint tex = 0;
    if (!t.empty() && t.rgb.size() >= static_cast<std::size_t>(t.width) * t.height * 3) {
      tex = UploadTexture(t);
    }
    support_textures.emplace(name, tex);
    return tex;
  }

  const GpuModel& ModelFor(int obj_id) {
    auto it = models.find(obj_id);
    if (it != models.end()) return it->second;
    std::shared_ptr<const Model> m = library.Get(obj_id);  // throws on unknown id
    return models.emplace(obj_id, Upload(m->mesh)).first->second;
  }

  void EnsureFramebuffer(int w, int h) {
    if (fbo && fb_width == w && fb_height == h) return;
    if (fbo) {
      glDeleteFramebuffers(1, &fbo);
      GLuint rbs[4] = {rb_color, rb_z, rb_id, rb_depth};
      glDeleteRenderbuffers(4, rbs);
    }
    glGenFramebuffers(1, &fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    const auto make_rb = [&](GLenum format, GLenum attachment) {
      GLuint rb = 0;
      glGenRenderbuffers(1, &rb);
      glBindRenderbuffer(GL_RENDERBUFFER, rb);
      glRenderbufferStorage(GL_RENDERBUFFER, format, w, h);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, attachment, GL_RENDERBUFFER, rb);
      return rb;
    };
    rb_color = make_rb(GL_RGBA8, GL_COLOR_ATTACHMENT0);
    rb_z = make_rb(GL_R32F, GL_COLOR_ATTACHMENT1);
    rb_id = make_rb(GL_R16UI, GL_COLOR_ATTACHMENT2);
    rb_depth = make_rb(GL_DEPTH_COMPONENT32F, GL_DEPTH_ATTACHMENT);
    const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
    if (status != GL_FRAMEBUFFER_COMPLETE) {
      throw std::runtime_error("GlRasterizer: framebuffer incomplete (status " +
                               std::to_string(status) + ") at " + std::to_string(w) + "x" +
                               std::to_string(h));
    }
    fb_width = w;
    fb_height = h;
    CheckGl("framebuffer");
  }

  void Draw(const GpuModel& g, const Eigen::Isometry3d& cam_from_obj, unsigned id,
            float plane_uv_scale) {
    const Eigen::Matrix4f m = cam_from_obj.matrix().cast<float>();
    glUniformMatrix4fv(u_cam_from_obj, 1, GL_FALSE, m.data());
    glUniform1ui(u_id, id);
    glUniform1i(u_use_vcolor, g.has_colors ? 1 : 0);
    glUniform1f(u_plane_uv_scale, plane_uv_scale);
    glUniform1i(u_flat, g.flat ? 1 : 0);
    glBindVertexArray(g.vao);
    for (const DrawRange& r : g.ranges) {
      const Material& mat = g.materials[r.material];
      const Eigen::Vector3f& c = mat.base_color;
      glUniform3f(u_base_color, c.x(), c.y(), c.z());
      const GLuint tex = g.textures[r.material];
      glUniform1i(u_use_texture, tex ? 1 : 0);
      glActiveTexture(GL_TEXTURE0);
      glBindTexture(GL_TEXTURE_2D, tex);
      glDrawElements(GL_TRIANGLES, r.count, GL_UNSIGNED_INT,
                     reinterpret_cast<const void*>(sizeof(std::uint32_t) * r.first));
    }
    glBindVertexArray(0);
  }

  static void CheckCamera(const CameraSpec& camera) {
    std::string error;
    if (!camera.intrinsics.IsValid(&error)) {
      throw std::invalid_argument("GlRasterizer::Render: camera '" + camera.name +
                                  "': " + error);
    }
    if (!(camera.min_depth_m > 0) || !(camera.max_depth_m > camera.min_depth_m)) {
      throw std::invalid_argument("GlRasterizer::Render: camera '" + camera.name +
                                  "': need 0 < min_depth < max_depth, got " +
                                  std::to_string(camera.min_depth_m) + ", " +
                                  std::to_string(camera.max_depth_m));
    }
  }

  // Binds the framebuffer of w x h, sets the fixed state and clears the three targets.
  void BeginFrame(const Scene& scene, int w, int h) {
    EnsureFramebuffer(w, h);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    const GLenum bufs[3] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2};
    glDrawBuffers(3, bufs);
    glViewport(0, 0, w, h);
    glDisable(GL_CULL_FACE);
    glDisable(GL_BLEND);
    glDisable(GL_DITHER);
    glDisable(GL_MULTISAMPLE);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDepthMask(GL_TRUE);
    const GLfloat bg[4] = {scene.background.x(), scene.background.y(),
                           scene.background.z(), 1.0f};
    const GLfloat zero_z[4] = {0, 0, 0, 0};
    const GLuint zero_id[4] = {0, 0, 0, 0};
    const GLfloat one = 1.0f;
    glClearBufferfv(GL_COLOR, 0, bg);
    glClearBufferfv(GL_COLOR, 1, zero_z);
    glClearBufferuiv(GL_COLOR, 2, zero_id);
    glClearBufferfv(GL_DEPTH, 0, &one);
  }

  // The program's uniforms: projection, depth range, ambient and the lights (camera frame).
  void SetUniforms(const Scene& scene, const CameraSpec& camera) {
    glUseProgram(program);
    // Like the ray caster, surfaces outside [min_depth, max_depth] still occlude (and keep
    // their instance id) but get depth 0: clip only very near / far, zero z afterwards.
    const double near_clip = std::min(1e-3, 0.5 * camera.min_depth_m);
    const double far_clip = std::max(1e4, 10.0 * camera.max_depth_m);
    const Eigen::Matrix4f proj = ProjectionFromIntrinsics(camera.intrinsics, near_clip, far_clip);
    glUniformMatrix4fv(u_proj, 1, GL_FALSE, proj.data());
    glUniform1f(u_depth_far, static_cast<float>(far_clip));
    glUniform1i(u_tex, 0);
    glUniform1f(u_ambient, static_cast<float>(scene.ambient));
    const Eigen::Isometry3d cam_from_world = camera.world_from_cam.inverse();
    const int num_lights = std::min<int>(static_cast<int>(scene.lights.size()), kMaxLights);
    std::vector<GLint> types(kMaxLights, 0);
    std::vector<GLfloat> vecs(3 * kMaxLights, 0.0f), intens(kMaxLights, 0.0f);
    for (int i = 0; i < num_lights; ++i) {
      const Light& l = scene.lights[i];
      Eigen::Vector3d v;
      if (l.type == Light::Type::kDirectional) {
        types[i] = 0;
        const Eigen::Vector3d to_light = l.direction.norm() > 0
                                             ? Eigen::Vector3d(-l.direction.normalized())
                                             : Eigen::Vector3d::UnitZ();
        v = cam_from_world.linear() * to_light;
      } else {
        types[i] = 1;
        v = cam_from_world * l.position;
      }
      for (int k = 0; k < 3; ++k) vecs[3 * i + k] = static_cast<float>(v[k]);
      intens[i] = static_cast<float>(l.intensity);
    }
    glUniform1i(u_num_lights, num_lights);
    glUniform1iv(u_light_type, kMaxLights, types.data());
    glUniform3fv(u_light_vec, kMaxLights, vecs.data());
    glUniform1fv(u_light_intensity, kMaxLights, intens.data());
  }

  // The support plane (if any) and every instance (id k + 1).
  void DrawScene(const Scene& scene, const Eigen::Isometry3d& cam_from_world) {
    if (scene.support.enabled && scene.support.size_x > 0 && scene.support.size_y > 0) {
      // The quad in world coordinates (metres): the texture is sampled at world xy / scale.
      const float hx = static_cast<float>(0.5 * scene.support.size_x);
      const float hy = static_cast<float>(0.5 * scene.support.size_y);
      const float corners[4][2] = {{-hx, -hy}, {hx, -hy}, {hx, hy}, {-hx, hy}};
      std::vector<Vertex> verts(4);
      for (int i = 0; i < 4; ++i) {
        verts[i] = Vertex{{corners[i][0], corners[i][1], 0.0f}, {0, 0, 1}, {0, 0}, {1, 1, 1}};
      }
      glBindBuffer(GL_ARRAY_BUFFER, plane.vbo);
      glBufferSubData(GL_ARRAY_BUFFER, 0, sizeof(Vertex) * 4, verts.data());
      glBindBuffer(GL_ARRAY_BUFFER, 0);
      plane.materials[0].base_color = scene.support.color;
      plane.textures[0] = SupportTexture(scene.support.texture);
      const float scale = static_cast<float>(
          scene.support.texture_scale > 0 ? scene.support.texture_scale : 1.0);
      Draw(plane, cam_from_world, 0u, scale);
    }
    for (std::size_t k = 0; k < scene.instances.size(); ++k) {
      const ObjectInstance& inst = scene.instances[k];
      const GpuModel& g = ModelFor(inst.obj_id);
      Draw(g, cam_from_world * inst.world_from_obj, static_cast<unsigned>(k + 1), 0.0f);
    }
    glFinish();
    CheckGl("draw");
  }

  // Colour, depth (0 outside the camera's range) and ids back from the framebuffer.
  GlFrame ReadBack(const CameraSpec& camera, int w, int h) {
    GlFrame out;
    out.depth.create(h, w, CV_32F);
    out.instance_ids.create(h, w, CV_16U);
    cv::Mat rgba(h, w, CV_8UC4);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadBuffer(GL_COLOR_ATTACHMENT0);
    glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data);
    glReadBuffer(GL_COLOR_ATTACHMENT1);
    glReadPixels(0, 0, w, h, GL_RED, GL_FLOAT, out.depth.data);
    glReadBuffer(GL_COLOR_ATTACHMENT2);
    glReadPixels(0, 0, w, h, GL_RED_INTEGER, GL_UNSIGNED_SHORT, out.instance_ids.data);
    CheckGl("read-back");
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    cv::cvtColor(rgba, out.color, cv::COLOR_RGBA2BGR);
    const float zmin = static_cast<float>(camera.min_depth_m);
    const float zmax = static_cast<float>(camera.max_depth_m);
    for (int y = 0; y < h; ++y) {
      float* z = out.depth.ptr<float>(y);
      for (int x = 0; x < w; ++x) {
        if (!(z[x] >= zmin && z[x] <= zmax)) z[x] = 0.0f;
      }
    }
    return out;
  }

  GlFrame Render(const Scene& scene, const CameraSpec& camera) {
    CheckCamera(camera);
    std::lock_guard<std::mutex> lock(mutex);
    MakeCurrent();
    struct ReleaseOnExit {
      ~ReleaseOnExit() { Impl::Release(); }
    } release_on_exit;
    const int w = camera.intrinsics.width, h = camera.intrinsics.height;
    BeginFrame(scene, w, h);
    SetUniforms(scene, camera);
    DrawScene(scene, camera.world_from_cam.inverse());
    return ReadBack(camera, w, h);
  }

};

GlRasterizer::GlRasterizer(const ModelLibrary& library)
    : impl_(std::make_unique<Impl>(library)) {
  try {
    impl_->Init();
  } catch (...) {
    Impl::Release();
    if (impl_->context) OSMesaDestroyContext(impl_->context);
    impl_->context = nullptr;
    throw;
  }
}

GlRasterizer::~GlRasterizer() {
  if (!impl_ || !impl_->context) return;
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (OSMesaMakeCurrent(impl_->context, impl_->dummy_buffer.data(), GL_UNSIGNED_BYTE, 4, 4)) {
    for (auto& [id, g] : impl_->models) impl_->Free(g);
    if (!impl_->plane.textures.empty()) impl_->plane.textures[0] = 0;  // owned below
    impl_->Free(impl_->plane);
    for (auto& [name, tex] : impl_->support_textures)
      if (tex) glDeleteTextures(1, &tex);
    if (impl_->fbo) {
      glDeleteFramebuffers(1, &impl_->fbo);
      GLuint rbs[4] = {impl_->rb_color, impl_->rb_z, impl_->rb_id, impl_->rb_depth};
      glDeleteRenderbuffers(4, rbs);
    }
    if (impl_->program) glDeleteProgram(impl_->program);
    Impl::Release();
  }
  OSMesaDestroyContext(impl_->context);
}

GlFrame GlRasterizer::Render(const Scene& scene, const CameraSpec& camera) {
  return impl_->Render(scene, camera);
}

std::string GlRasterizer::GlVersion() const { return impl_->version; }

}  // namespace testbed
