// The field machinery: a struct's fields declared once, each with its name, its member, the
// bound it must satisfy and its doc string (unit in brackets); the default is the value of a
// default-constructed struct. One list serves validation (check_fields), the parameter names of
// sweeps and Monte Carlo, the Python binding and the Python facade (`_core.<Struct>.fields()`).
// The lists themselves sit beside their structs (controllers.hpp) or in fields.hpp.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include "hsuv/params.hpp"

namespace hsuv {

/// What a field's value must satisfy (each entry of a vector field). Any: no check of its own
/// (a choice, a flag, a table checked by validate(), a nested struct checked by its validate()).
enum class Bound {
  Any,
  Finite,         ///< finite
  Positive,       ///< finite, > 0
  NonNegative,    ///< finite, >= 0
  PositiveOrInf,  ///< > 0, +inf allowed (no limit)
  UnitInterval,   ///< finite, in [0, 1]
  FiniteOrNaN,    ///< not infinite (NaN means "not given")
};

/// What else a field is.
enum FieldFlags : unsigned {
  kParameter = 1u,  ///< a scalar one may sweep by name (<group>.<field>), if it is a number
  kBound = 2u,      ///< bound to Python
  kDefaultFlags = kParameter | kBound,
  kNotParameter = kBound,  ///< bound, but not a sweep parameter (e.g. set from another field)
  kInternal = 0u,          ///< neither (a test switch)
};

template <class Owner, class T>
struct Field {
  using owner_type = Owner;
  using value_type = T;
  const char* name;
  T Owner::*member;
  Bound bound;
  const char* doc;                  ///< what it is, its unit in brackets
  unsigned flags = kDefaultFlags;
  const char* bound_text = nullptr;  ///< the bound in words when the default wording is not enough

  bool is_parameter() const { return (flags & kParameter) != 0u && std::is_same_v<T, double>; }
  bool is_bound() const { return (flags & kBound) != 0u; }
};

template <class Owner, class T>
constexpr Field<Owner, T> field(const char* name, T Owner::*member, Bound bound, const char* doc,
                                unsigned flags = kDefaultFlags, const char* bound_text = nullptr) {
  return Field<Owner, T>{name, member, bound, doc, flags, bound_text};
}

/// The bound in the words of the error messages ("> 0", "finite", ...); "" for Bound::Any.
inline const char* bound_text(Bound b) {
  switch (b) {
    case Bound::Any: return "";
    case Bound::Finite: return "finite";
    case Bound::Positive: return "> 0";
    case Bound::NonNegative: return ">= 0";
    case Bound::PositiveOrInf: return "> 0";
    case Bound::UnitInterval: return "in [0, 1]";
    case Bound::FiniteOrNaN: return "finite or NaN";
  }
  return "";
}
template <class F>
const char* bound_text(const F& f) {
  return f.bound_text != nullptr ? f.bound_text : bound_text(f.bound);
}

/// The list of each struct: `field_list(FieldsOf<Struct>{})` returns a tuple of Field, in the
/// order of the struct's declaration; `field_owner(FieldsOf<Struct>{})` the owner named in errors.
template <class Owner>
struct FieldsOf {};

namespace detail {
/// Throws "<owner>.<field> must be <bound> (got <value>)" if the value is outside its bound.
inline void check_bound(const std::string& name, double v, Bound b, const char* text) {
  switch (b) {
    case Bound::Any: return;
    case Bound::Finite: return require_finite(name, v);
    case Bound::Positive: return require_positive(name, v);
    case Bound::NonNegative: return require_non_negative(name, v);
    case Bound::PositiveOrInf:
      if (std::isnan(v) || !(v > 0.0)) throw_invalid(name, text, v);
      return;
    case Bound::UnitInterval:
      require_finite(name, v);
      if (v < 0.0 || v > 1.0) throw_invalid(name, text, v);
      return;
    case Bound::FiniteOrNaN:
      if (std::isinf(v)) throw_invalid(name, text, v);
      return;
  }
}

template <class T, class = void>
struct has_validate : std::false_type {};
template <class T>
struct has_validate<T, std::void_t<decltype(std::declval<const T&>().validate())>> : std::true_type {};

template <class T, class = void>
struct has_fields : std::false_type {};
template <class T>
struct has_fields<T, std::void_t<decltype(field_list(FieldsOf<T>{}))>> : std::true_type {};

template <class T>
struct is_eigen_vector : std::false_type {};
template <int N>
struct is_eigen_vector<Eigen::Matrix<double, N, 1>> : std::true_type {};
}  // namespace detail

/// Calls f(field) for each field of Owner's list, in order.
template <class Owner, class F>
void for_each_field(F&& f) {
  std::apply([&](const auto&... fields) { (f(fields), ...); }, field_list(FieldsOf<Owner>{}));
}

/// The owner named in Owner's error messages ("VehicleParams", "PidController", ...).
template <class Owner>
std::string field_owner() {
  return field_owner(FieldsOf<Owner>{});
}

/// The bound checks of every field of a struct, in the order of its list: the one
/// implementation of the per-field part of validate(). Nested structs are validated by theirs.
template <class Owner>
void check_fields(const Owner& obj) {
  const std::string owner = field_owner<Owner>() + ".";
  for_each_field<Owner>([&](const auto& f) {
    using T = typename std::decay_t<decltype(f)>::value_type;
    const T& v = obj.*(f.member);
    if constexpr (std::is_floating_point_v<T>) {
      detail::check_bound(owner + f.name, v, f.bound, bound_text(f));
    } else if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
      if (f.bound != Bound::Any && f.bound != Bound::FiniteOrNaN)
        detail::check_bound(owner + f.name, static_cast<double>(v), f.bound, bound_text(f));
    } else if constexpr (detail::is_eigen_vector<T>::value) {
      for (Eigen::Index j = 0; j < v.size(); ++j)
        detail::check_bound(owner + f.name + "[" + std::to_string(j) + "]", v[j], f.bound, bound_text(f));
    } else if constexpr (detail::has_validate<T>::value) {
      v.validate();
    }
  });
}

/// The number fields one may set by name (sweeps, Monte Carlo, uncertainty): name and member,
/// built once.
template <class Owner>
const std::vector<std::pair<const char*, double Owner::*>>& parameter_fields() {
  static const auto fields = [] {
    std::vector<std::pair<const char*, double Owner::*>> out;
    for_each_field<Owner>([&](const auto& f) {
      using T = typename std::decay_t<decltype(f)>::value_type;
      if constexpr (std::is_same_v<T, double>)
        if (f.is_parameter()) out.emplace_back(f.name, f.member);
    });
    return out;
  }();
  return fields;
}

/// f(name, value) for each parameter of `obj` and of the structs nested in it (named by their
/// own fields' names), in the order of the lists; `obj` may be const.
template <class Owner, class F>
void for_each_parameter(Owner& obj, F&& f) {
  using Plain = std::remove_const_t<Owner>;
  for_each_field<Plain>([&](const auto& field) {
    using T = typename std::decay_t<decltype(field)>::value_type;
    if constexpr (std::is_same_v<T, double>) {
      if (field.is_parameter()) f(field.name, obj.*(field.member));
    } else if constexpr (detail::has_fields<T>::value) {
      for_each_parameter(obj.*(field.member), f);
    }
  });
}

}  // namespace hsuv
