// For the module check (scripts/check_modules.py): modules with members the framework never
// calls. The check must report each of the five, and nothing else (tests/core/CMakeLists.txt).
#pragma once

#include <string>
#include <vector>

#include "sensorclouds/core/module.hpp"

struct MisspelledProcessor {
  static constexpr std::string_view name = "misspelled";
  using contract = sc::Contract<sc::ModelIn<"x", float>, sc::ModelOut<"y", float>>;
  float gain = 2.0f;                                  // a parameter: fine
  static constexpr sc::ProcessorScope scope_ = sc::ProcessorScope::all;  // reported: scope_
  void begin_cylce() {}                               // reported: begin_cylce
  std::vector<std::string> extra_read() const { return {}; }  // reported: extra_read
  template <class V>
  void operator()(V& v) const {
    v.template write<"y">(gain * v.template read<"x">());
  }

 private:
  void helper() const {}  // private: fine
};

struct MisspelledAggregator {
  static constexpr std::string_view name = "misspelled_mean";
  template <class T>
  static constexpr bool accepts = true;
  template <class T>
  using Output = T;
  template <class T>
  struct State {
    T sum{};
  };
  static constexpr bool persistant = true;  // reported: persistant
  template <class T>
  void accumulate(State<T>& s, const T& v, float) const {
    s.sum += v;
  }
  template <class T>
  void finalise(const State<T>& s, T& out) const {  // reported: finalise
    out = s.sum;
  }
};
