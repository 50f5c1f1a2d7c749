// libsdformat's own frame resolution, for tests/manta/sdf/test_tree_libsdformat.py: prints
// every link, joint and frame of a model file with its pose resolved in the top model's frame
// (nested models composed in), and each joint's axis in that frame:
//     link NAME x y z qw qx qy qz
//     joint NAME x y z qw qx qy qz ax ay az
//     frame NAME x y z qw qx qy qz
// Build (Debian/Ubuntu: apt-get install libsdformat-dev):
//     g++ tests/support/sdf_poses.cc $(pkg-config --cflags --libs sdformat12) -o sdf_poses
// and point MANTA_SDF_POSES at the binary.
#include <iomanip>
#include <iostream>
#include <string>

#include <sdf/sdf.hh>

using Pose = ignition::math::Pose3d;

static void print(const std::string &kind, const std::string &name, const Pose &p) {
  std::cout << kind << " " << name << " " << p.Pos().X() << " " << p.Pos().Y() << " "
            << p.Pos().Z() << " " << p.Rot().W() << " " << p.Rot().X() << " " << p.Rot().Y()
            << " " << p.Rot().Z();
}

static int walk(const sdf::Model *m, const Pose &at, const std::string &prefix) {
  int bad = 0;
  for (uint64_t i = 0; i < m->LinkCount(); ++i) {
    const sdf::Link *l = m->LinkByIndex(i);
    Pose p;
    bad += l->SemanticPose().Resolve(p, "__model__").size();
    print("link", prefix + l->Name(), at * p);
    std::cout << "\n";
  }
  for (uint64_t i = 0; i < m->JointCount(); ++i) {
    const sdf::Joint *j = m->JointByIndex(i);
    Pose p;
    bad += j->SemanticPose().Resolve(p, "__model__").size();
    print("joint", prefix + j->Name(), at * p);
    ignition::math::Vector3d xyz(0, 0, 1);
    if (j->Axis(0)) bad += j->Axis(0)->ResolveXyz(xyz, "__model__").size();
    xyz = at.Rot().RotateVector(xyz);
    std::cout << " " << xyz.X() << " " << xyz.Y() << " " << xyz.Z() << "\n";
  }
  for (uint64_t i = 0; i < m->FrameCount(); ++i) {
    const sdf::Frame *f = m->FrameByIndex(i);
    Pose p;
    bad += f->SemanticPose().Resolve(p, "__model__").size();
    print("frame", prefix + f->Name(), at * p);
    std::cout << "\n";
  }
  for (uint64_t i = 0; i < m->ModelCount(); ++i) {
    const sdf::Model *n = m->ModelByIndex(i);
    Pose p;
    bad += n->SemanticPose().Resolve(p, "__model__").size();
    bad += walk(n, at * p, prefix + n->Name() + "::");
  }
  return bad;
}

int main(int argc, char **argv) {
  if (argc != 2) {
    std::cerr << "usage: sdf_poses MODEL.sdf\n";
    return 2;
  }
  std::cout << std::setprecision(17);
  sdf::Root root;
  sdf::Errors errors = root.Load(argv[1]);
  for (const auto &e : errors) std::cerr << e << "\n";
  if (!root.Model()) return 1;
  // load errors (a visual's material, say) are printed; only a frame that does not resolve
  // fails
  return walk(root.Model(), Pose(), "") ? 1 : 0;
}
