// Binding a contract's slots to model fields by name, once, at registration.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "sensorclouds/core/contract.hpp"
#include "sensorclouds/core/module.hpp"

namespace sc {

/// Raised by registration and by the pipeline build; the message names the module and field.
class BuildError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct BoundSlot {
  std::string slot;   // the contract's name
  std::string field;  // the model field (or frame column) it stands for
  FieldType type = FieldType::f32;
  Role role = Role::model_in;
};

/// Resolves each slot of C to its field: the binding's name, or the slot's own name.
template <class C>
std::vector<BoundSlot> bind_slots(std::string_view module, const Bindings& bindings) {
  std::vector<BoundSlot> out;
  for (const SlotInfo& s : C::slots)
    out.push_back({std::string(s.name), std::string(s.name), s.type, s.role});
  for (const auto& [slot, field] : bindings) {
    bool found = false;
    for (BoundSlot& b : out) {
      if (b.slot == slot) {
        if (field.empty())
          throw BuildError("module '" + std::string(module) + "': slot '" + slot +
                           "' is bound to an empty field name");
        b.field = field;
        found = true;
      }
    }
    if (!found) {
      std::string names;
      for (const SlotInfo& s : C::slots) names += (names.empty() ? "" : ", ") + std::string(s.name);
      throw BuildError("module '" + std::string(module) + "': binding names no slot '" + slot +
                       "' (its contract has: " + names + ")");
    }
  }
  return out;
}

}  // namespace sc
