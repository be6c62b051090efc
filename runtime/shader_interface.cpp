// SPIR-V reading for the host-kernel contract: decorations, types and variables only.
#include "runtime/shader_interface.h"

#include <algorithm>
#include <map>

#include "runtime/error.h"

namespace flexvo::vk {
namespace {

// SPIR-V opcodes, decorations and storage classes read here (SPIR-V 1.3 specification).
constexpr uint32_t kMagic = 0x07230203u;
constexpr uint32_t kOpTypeInt = 21, kOpTypeFloat = 22, kOpTypeVector = 23, kOpTypeArray = 28,
                   kOpTypeStruct = 30, kOpTypePointer = 32, kOpConstant = 43, kOpVariable = 59,
                   kOpDecorate = 71, kOpMemberDecorate = 72;
constexpr uint32_t kDecorationArrayStride = 6, kDecorationBinding = 33,
                   kDecorationDescriptorSet = 34, kDecorationOffset = 35;
constexpr uint32_t kStoragePushConstant = 9;

struct Module {
  std::map<uint32_t, std::vector<uint32_t>> types;  // id -> instruction (opcode first)
  std::map<uint32_t, uint32_t> constants;           // id -> 32-bit value
  std::map<uint32_t, uint32_t> binding, set, array_stride;
  std::map<std::pair<uint32_t, uint32_t>, uint32_t> member_offset;
  std::vector<std::pair<uint32_t, uint32_t>> variables;  // (pointer type, id) of each variable
};

// Bytes a value of type `id` occupies in its block (the extent of its last member for structs).
uint32_t size_of(const Module& m, uint32_t id, const std::string& name) {
  const auto bad = [&] {
    return Error("kernel " + name + ": push-constant block holds a type this check cannot size");
  };
  const auto t = m.types.find(id);
  if (t == m.types.end()) throw bad();
  const auto& in = t->second;
  switch (in[0]) {
    case kOpTypeInt:
    case kOpTypeFloat:
      return in[2] / 8;
    case kOpTypeVector:
      return in[3] * size_of(m, in[2], name);
    case kOpTypeArray: {
      const auto n = m.constants.find(in[3]);
      const auto stride = m.array_stride.find(id);
      if (n == m.constants.end() || stride == m.array_stride.end()) throw bad();
      return n->second * stride->second;
    }
    case kOpTypeStruct: {
      uint32_t end = 0;
      for (uint32_t k = 0; k + 2 < in.size(); ++k) {
        const auto offset = m.member_offset.find({id, k});
        if (offset == m.member_offset.end()) throw bad();
        end = std::max(end, offset->second + size_of(m, in[2 + k], name));
      }
      return end;
    }
    default:
      throw bad();
  }
}

}  // namespace

ShaderInterface shader_interface(const std::string& name, std::span<const uint32_t> words) {
  if (words.size() < 5 || words[0] != kMagic) throw Error("kernel " + name + ": not SPIR-V");
  Module m;
  for (size_t i = 5; i < words.size();) {
    const uint32_t count = words[i] >> 16, op = words[i] & 0xffffu;
    if (count == 0 || i + count > words.size())
      throw Error("kernel " + name + ": truncated SPIR-V instruction at word " + std::to_string(i));
    const std::span<const uint32_t> in = words.subspan(i, count);
    if (op == kOpDecorate && count >= 4) {
      if (in[2] == kDecorationBinding) m.binding[in[1]] = in[3];
      if (in[2] == kDecorationDescriptorSet) m.set[in[1]] = in[3];
      if (in[2] == kDecorationArrayStride) m.array_stride[in[1]] = in[3];
    } else if (op == kOpMemberDecorate && count >= 5 && in[3] == kDecorationOffset) {
      m.member_offset[{in[1], in[2]}] = in[4];
    } else if ((op >= kOpTypeInt && op <= kOpTypePointer) && count >= 2) {
      m.types[in[1]] = std::vector<uint32_t>(in.begin(), in.end());
      m.types[in[1]][0] = op;
    } else if (op == kOpConstant && count == 4) {
      m.constants[in[2]] = in[3];
    } else if (op == kOpVariable && count >= 4) {
      m.variables.push_back({in[1], in[2]});
    }
    i += count;
  }
  ShaderInterface out;
  for (const auto& [type, id] : m.variables) {
    if (const auto b = m.binding.find(id); b != m.binding.end()) {
      const auto s = m.set.find(id);
      const uint32_t set = s == m.set.end() ? 0 : s->second;
      if (set != 0)
        throw Error("kernel " + name + ": binding " + std::to_string(b->second) + " is in set " +
                    std::to_string(set) + ", the runtime binds set 0 only");
      out.bindings.push_back(b->second);
    }
    const auto p = m.types.find(type);
    if (p != m.types.end() && p->second[0] == kOpTypePointer && p->second.size() >= 4 &&
        p->second[2] == kStoragePushConstant)
      out.push_constant_bytes = size_of(m, p->second[3], name);
  }
  std::sort(out.bindings.begin(), out.bindings.end());
  return out;
}

}  // namespace flexvo::vk
