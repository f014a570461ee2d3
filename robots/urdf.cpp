#include "robots/urdf.h"

#include <tinyxml2.h>

#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <vector>

#include "core/io.h"

namespace curricullm {

namespace {

using tinyxml2::XMLElement;

class Parser {
 public:
  explicit Parser(std::string source) : source_(std::move(source)) {}

  // "<joint name="j1"> <limit>": the nearest named ancestor, then the unnamed elements below it.
  std::string describe(const XMLElement* e) const {
    std::vector<const XMLElement*> chain;
    for (const XMLElement* at = e; at; at = at->Parent() ? at->Parent()->ToElement() : nullptr) {
      chain.push_back(at);
      if (at->Attribute("name") &&
          (std::string_view(at->Name()) == "link" || std::string_view(at->Name()) == "joint" ||
           std::string_view(at->Name()) == "robot"))
        break;
    }
    std::string out;
    for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
      if (!out.empty()) out += " ";
      out += "<" + std::string((*it)->Name());
      if (const char* name = (*it)->Attribute("name"); name && it == chain.rbegin())
        out += " name=\"" + std::string(name) + "\"";
      out += ">";
    }
    return out;
  }
  std::string where(const XMLElement* e) const {
    return source_ + ":" + std::to_string(e->GetLineNum()) + ": " + describe(e);
  }
  [[noreturn]] void fail(const XMLElement* e, const std::string& what) const {
    throw std::invalid_argument(where(e) + ": " + what);
  }

  const char* required(const XMLElement* e, const char* attribute) const {
    const char* v = e->Attribute(attribute);
    if (!v) fail(e, std::string("attribute '") + attribute + "' is missing");
    return v;
  }
  const XMLElement* required_child(const XMLElement* e, const char* name) const {
    const XMLElement* c = e->FirstChildElement(name);
    if (!c) fail(e, std::string("missing <") + name + ">");
    return c;
  }

  // `count` whitespace-separated finite numbers.
  std::vector<double> numbers(const XMLElement* e, const char* attribute, const char* text,
                              size_t count) const {
    std::vector<double> out;
    const char* p = text;
    for (;;) {
      while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r') ++p;
      if (!*p) break;
      char* end = nullptr;
      double v = std::strtod(p, &end);
      if (end == p || !std::isfinite(v) ||
          (*end && *end != ' ' && *end != '\t' && *end != '\n' && *end != '\r'))
        fail(e, std::string("attribute ") + attribute + "=\"" + text + "\" is not " +
                    std::to_string(count) + (count == 1 ? " number" : " numbers"));
      out.push_back(v);
      p = end;
    }
    if (out.size() != count)
      fail(e, std::string("attribute ") + attribute + "=\"" + text + "\" is not " +
                  std::to_string(count) + (count == 1 ? " number" : " numbers"));
    return out;
  }
  double number(const XMLElement* e, const char* attribute) const {
    return numbers(e, attribute, required(e, attribute), 1)[0];
  }
  double number_or(const XMLElement* e, const char* attribute, double fallback) const {
    const char* v = e->Attribute(attribute);
    return v ? numbers(e, attribute, v, 1)[0] : fallback;
  }
  btVector3 vector_or(const XMLElement* e, const char* attribute, const btVector3& fallback) const {
    const char* v = e->Attribute(attribute);
    if (!v) return fallback;
    std::vector<double> n = numbers(e, attribute, v, 3);
    return btVector3(btScalar(n[0]), btScalar(n[1]), btScalar(n[2]));
  }

  // <origin xyz rpy>: translate(xyz) * Rz(yaw) * Ry(pitch) * Rx(roll); identity when absent.
  btTransform origin(const XMLElement* parent) const {
    const XMLElement* o = parent->FirstChildElement("origin");
    if (!o) return btTransform::getIdentity();
    btVector3 xyz = vector_or(o, "xyz", btVector3(0, 0, 0));
    btVector3 rpy = vector_or(o, "rpy", btVector3(0, 0, 0));
    return pose_xyz_rpy(xyz, rpy);
  }

  RobotLink link(const XMLElement* e) const {
    RobotLink l;
    l.name = required(e, "name");
    l.source = where(e);
    if (const XMLElement* in = e->FirstChildElement("inertial")) {
      btTransform frame = origin(in);
      l.mass = btScalar(number(required_child(in, "mass"), "value"));
      if (l.mass < 0) fail(in->FirstChildElement("mass"), "mass must be >= 0");
      const XMLElement* i = required_child(in, "inertia");
      btScalar ixx = btScalar(number(i, "ixx")), ixy = btScalar(number(i, "ixy"));
      btScalar ixz = btScalar(number(i, "ixz")), iyy = btScalar(number(i, "iyy"));
      btScalar iyz = btScalar(number(i, "iyz")), izz = btScalar(number(i, "izz"));
      btMatrix3x3 tensor(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz);
      const btMatrix3x3& r = frame.getBasis();
      l.inertia = r * tensor * r.transpose();
      l.com = frame.getOrigin();
    }
    for (const XMLElement* c = e->FirstChildElement("collision"); c;
         c = c->NextSiblingElement("collision")) {
      RobotShape s;
      s.origin = origin(c);
      const XMLElement* g = required_child(c, "geometry");
      if (const XMLElement* box = g->FirstChildElement("box")) {
        s.kind = RobotShape::Kind::kBox;
        std::vector<double> n = numbers(box, "size", required(box, "size"), 3);
        s.size = btVector3(btScalar(n[0]), btScalar(n[1]), btScalar(n[2]));
        if (!(n[0] > 0 && n[1] > 0 && n[2] > 0)) fail(box, "box sizes must be > 0");
      } else if (const XMLElement* cyl = g->FirstChildElement("cylinder")) {
        s.kind = RobotShape::Kind::kCylinder;
        double radius = number(cyl, "radius"), length = number(cyl, "length");
        if (!(radius > 0 && length > 0)) fail(cyl, "cylinder radius and length must be > 0");
        s.size = btVector3(btScalar(radius), btScalar(length), 0);
      } else if (const XMLElement* sph = g->FirstChildElement("sphere")) {
        s.kind = RobotShape::Kind::kSphere;
        double radius = number(sph, "radius");
        if (!(radius > 0)) fail(sph, "sphere radius must be > 0");
        s.size = btVector3(btScalar(radius), 0, 0);
      } else if (const XMLElement* other = g->FirstChildElement()) {
        fail(other, std::string("collision geometry <") + other->Name() +
                        "> is not supported (use box, cylinder or sphere)");
      } else {
        fail(g, "empty <geometry>");
      }
      l.shapes.push_back(s);
    }
    return l;
  }

  RobotJoint joint(const XMLElement* e) const {
    RobotJoint j;
    j.name = required(e, "name");
    j.source = where(e);
    std::string type = required(e, "type");
    if (type == "revolute")
      j.kind = JointKind::kRevolute;
    else if (type == "fixed")
      j.kind = JointKind::kFixed;
    else
      fail(e, "unsupported joint type '" + type + "' (supported: revolute, fixed)");
    j.parent = required(required_child(e, "parent"), "link");
    j.child = required(required_child(e, "child"), "link");
    j.origin = origin(e);
    if (j.kind == JointKind::kFixed) return j;  // axis and limits are meaningless (often 0 0 0)
    if (const XMLElement* a = e->FirstChildElement("axis")) {
      btVector3 axis = vector_or(a, "xyz", btVector3(1, 0, 0));
      if (!(axis.length() > 1e-9f)) fail(a, "axis has zero length");
      j.axis = axis.normalized();
    }
    const XMLElement* limit = required_child(e, "limit");
    j.lower = btScalar(number_or(limit, "lower", 0));
    j.upper = btScalar(number_or(limit, "upper", 0));
    j.effort = btScalar(number(limit, "effort"));
    j.velocity = btScalar(number(limit, "velocity"));
    if (!(j.lower <= j.upper))
      fail(limit,
           "lower limit " + std::to_string(j.lower) + " > upper limit " + std::to_string(j.upper));
    return j;
  }

  RobotDescription robot(const XMLElement* root) const {
    if (std::string_view(root->Name()) != "robot") fail(root, "the root element must be <robot>");
    RobotDescription d;
    d.name = required(root, "name");
    for (const XMLElement* e = root->FirstChildElement(); e; e = e->NextSiblingElement()) {
      std::string_view tag = e->Name();
      if (tag == "link")
        d.links.push_back(link(e));
      else if (tag == "joint")
        d.joints.push_back(joint(e));
    }
    if (d.links.empty()) fail(root, "no <link> elements");
    check_robot_description(d);
    return d;
  }

 private:
  std::string source_;
};

}  // namespace

RobotDescription parse_urdf(std::string_view xml, const std::string& source_name) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.data(), xml.size()) != tinyxml2::XML_SUCCESS)
    throw std::invalid_argument(source_name + ":" + std::to_string(doc.ErrorLineNum()) +
                                ": malformed XML (" + doc.ErrorName() + ")");
  const XMLElement* root = doc.RootElement();
  if (!root) throw std::invalid_argument(source_name + ": no XML element (empty file?)");
  return Parser(source_name).robot(root);
}

RobotDescription load_urdf(const std::string& path) {
  try {
    return parse_urdf(read_file(path), path);
  } catch (const std::runtime_error& e) {  // unreadable file: a usage error, like bad URDF
    throw std::invalid_argument(e.what());
  }
}

}  // namespace curricullm
