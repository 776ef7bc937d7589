#include "sensorclouds/core/pipeline.hpp"

#include <algorithm>
#include <map>
#include <queue>
#include <set>
#include <sstream>

#include "sensorclouds/core/inserter_node.hpp"
#include "sensorclouds/modules/extremum.hpp"

namespace sc {
namespace {

std::string quoted(std::string_view s) {
  std::string q;
  q.reserve(s.size() + 2);
  q.push_back('\'');
  q.append(s);
  q.push_back('\'');
  return q;
}

std::string join(const std::vector<std::string>& v, std::string_view sep = ", ") {
  std::string out;
  for (const std::string& s : v) out += (out.empty() ? "" : std::string(sep)) + s;
  return out;
}

// Who writes a field, and as what.
struct Writer {
  std::string name;
  FieldType type;
  bool is_processor;
  std::size_t index;  // insert step or processor
};

// A node of the dependency graph.
struct GraphNode {
  int stage;
  std::string name;
};

struct Edge {
  std::size_t to;
  std::string field;
};

}  // namespace

InsertCounts& InsertCounts::operator+=(const InsertCounts& o) {
  frames += o.frames;
  frames_rejected += o.frames_rejected;
  points += o.points;
  inserted += o.inserted;
  non_finite += o.non_finite;
  out_of_grid += o.out_of_grid;
  not_placed += o.not_placed;
  overflow += o.overflow;
  return *this;
}

struct Pipeline::Impl {
  struct Feed {
    const AggregatorNode* node;
    std::array<int, 3> staging_slot{-1, -1, -1};

    /// Folds the first `count` staged entries into the aggregator.
    void accumulate(BlockStore& store, const Staging& st, std::size_t count, float weight) const {
      std::array<const void*, 3> values{};
      for (std::size_t g = 0; g < 3; ++g) {
        values[g] = staging_slot[g] < 0
                        ? nullptr
                        : st.values[static_cast<std::size_t>(staging_slot[g])].data();
      }
      node->accumulate(store, st.ids.data(), count, values.data(), weight);
    }
  };
  struct InsertStep {
    std::size_t device;
    std::shared_ptr<const InserterNode> node;
    std::unique_ptr<Staging> staging;
    // Several threads: large frames go through these wider staging areas in slices, three
    // slices in flight (one numbered, one accumulated, one run through the kernel).
    std::array<std::unique_ptr<Staging>, 3> wide;
    std::vector<Feed> feeds;
    std::vector<const void*> data_columns;
  };
  struct AggregatorEntry {
    std::string name;
    std::vector<std::string> fields;
    std::unique_ptr<AggregatorNode> node;
  };
  struct Step {
    StepInfo::Stage stage;
    std::size_t index;
  };

  std::vector<Device*> devices;
  std::vector<std::optional<PointFrame>> frames;
  std::vector<InsertStep> inserts;
  std::vector<AggregatorEntry> aggregators;
  std::vector<std::shared_ptr<ProcessorNode>> processors;
  // Per processor: the device a voxel-driven inserter samples, or none.
  std::vector<std::optional<std::size_t>> projection_device;
  std::vector<Step> order;
  std::size_t staging_bytes = 0;
  // Per executor thread: what the parallel passes of a wide insert dropped, and the voxels
  // whose block they did not find.
  std::vector<InsertCounts> thread_counts;
  std::vector<std::size_t> thread_missing;
};

namespace {

// Ray inserters on grids up to this size keep one bit per grid voxel (16 MiB at 512^3).
constexpr std::size_t kDenseRayBitsMaxN = 512;
// With several threads, frames of more than one chunk run in parallel passes over this many
// points at a time (coarse, so the threads hand off a few times per frame only).
constexpr std::size_t kWideEntries = 16 * Staging::kChunk;

// Block coordinates and local index of a voxel index.
std::uint32_t local_index(std::int32_t x, std::int32_t y, std::int32_t z) {
  constexpr int e = BlockStore::kEdgeBits;
  constexpr std::int32_t m = BlockStore::kEdge - 1;
  return static_cast<std::uint32_t>((x & m) | (y & m) << e | (z & m) << (2 * e));
}

// A wide insert's marker for a voxel whose block was not found by the parallel pass, and
// find_slots()'s, while it runs, for one whose block needs probing for.
constexpr std::uint32_t kMissing = BlockStore::kNone - 1;
constexpr std::uint32_t kProbe = BlockStore::kNone - 2;

// Entries [begin, end): each voxel's slot where its block exists (read-only, so several threads
// may run it at once), kMissing where not, kNone for dropped points (counted).
//
// Without a branch per point, so that it vectorises where gathers exist: a dropped point (a
// negative x, y or z) is looked up at voxel (0, 0, 0) and its slot then masked to kNone; the
// drops are counted in a second pass over the range, run only when there were any.
template <class Index>
std::size_t find_slots_with(const Index index, Staging& st, std::size_t begin, std::size_t end,
                            InsertCounts& counts) {
  constexpr int e = BlockStore::kEdgeBits;
  const std::int32_t* const ix = st.ix.data();
  const std::int32_t* const iy = st.iy.data();
  const std::int32_t* const iz = st.iz.data();
  std::uint32_t* const ids = st.ids.data();
  std::uint32_t missing = 0, far = 0;
  std::int32_t any_dropped = 0;
#pragma GCC ivdep
  for (std::size_t k = begin; k < end; ++k) {
    const std::int32_t bad = (ix[k] | iy[k] | iz[k]) >> 31;  // all ones for a dropped point
    any_dropped |= bad;
    const auto x = static_cast<std::uint32_t>(ix[k] & ~bad);
    const auto y = static_cast<std::uint32_t>(iy[k] & ~bad);
    const auto z = static_cast<std::uint32_t>(iz[k] & ~bad);
    const std::uint32_t b = index.find_near(x >> e, y >> e, z >> e);
    const std::uint32_t found =
        b == BlockStore::kNone  ? kMissing
        : b == BlockStore::kFar ? kProbe
                                : BlockStore::slot_of(b, local_index(static_cast<std::int32_t>(x),
                                                                     static_cast<std::int32_t>(y),
                                                                     static_cast<std::int32_t>(z)));
    const bool absent = bad == 0 && b == BlockStore::kNone;
    missing += absent ? 1u : 0u;
    ids[k] = bad != 0 ? BlockStore::kNone : found;
  }
  // A separate pass: counted in the loop above, the lookups would not vectorise.
  if constexpr (Index::kMayBeFar) {
    for (std::size_t k = begin; k < end; ++k) far += ids[k] == kProbe ? 1u : 0u;
  }
  if (far != 0) {
    // The few blocks whose index entries lie beyond the two entries looked at: probed.
    for (std::size_t k = begin; k < end; ++k) {
      if (ids[k] != kProbe) continue;
      const std::int32_t x = ix[k], y = iy[k], z = iz[k];
      const std::uint32_t b =
          index.find(static_cast<std::uint32_t>(x >> e), static_cast<std::uint32_t>(y >> e),
                     static_cast<std::uint32_t>(z >> e));
      missing += b == BlockStore::kNone ? 1u : 0u;
      ids[k] = b == BlockStore::kNone ? kMissing : BlockStore::slot_of(b, local_index(x, y, z));
    }
  }
  if (any_dropped != 0) {
    // Counted without a branch per point (invalid pixels follow no pattern): a point is dropped
    // when any index is negative, for the reason x's drop code gives (out of grid otherwise).
    std::uint32_t dropped = 0, non_finite = 0, not_placed = 0;
    for (std::size_t k = begin; k < end; ++k) {
      dropped += static_cast<std::uint32_t>((ix[k] | iy[k] | iz[k]) < 0);
      non_finite += static_cast<std::uint32_t>(ix[k] == kNonFinite);
      not_placed += static_cast<std::uint32_t>(ix[k] == kNotPlaced);
    }
    counts.non_finite += non_finite;
    counts.not_placed += not_placed;
    counts.out_of_grid += dropped - non_finite - not_placed;
  }
  return missing;
}

std::size_t find_slots(const BlockStore& store, Staging& st, std::size_t begin, std::size_t end,
                       InsertCounts& counts) {
  return store.has_direct_index() ? find_slots_with(store.direct_index(), st, begin, end, counts)
                                  : find_slots_with(store.index(), st, begin, end, counts);
}

// Serially, after find_slots(): the missing blocks allocated (all lookups redone when making
// room hands untouched blocks back), then every slot turned into its active-set number.
void allocate_and_touch(BlockStore& store, Staging& st, std::size_t count, std::size_t missing,
                        InsertCounts& counts) {
  constexpr int e = BlockStore::kEdgeBits;
  const std::size_t first = store.active_count();
  if (missing > 0) {
    const bool redo = store.needs_room(missing);
    if (redo) store.make_room(missing);
    // Consecutive points mostly fall into one block (a new surface's first frame misses every
    // block): the last block found is kept (nothing is released while this loop allocates).
    std::uint32_t last_bx = BlockStore::kNone, last_by = 0, last_bz = 0;
    std::uint32_t last = BlockStore::kNone;
    for (std::size_t k = 0; k < count; ++k) {
      const std::uint32_t slot = st.ids[k];
      if (slot == BlockStore::kNone || (!redo && slot != kMissing)) continue;
      const std::int32_t x = st.ix[k], y = st.iy[k], z = st.iz[k];
      const auto bx = static_cast<std::uint32_t>(x >> e), by = static_cast<std::uint32_t>(y >> e),
                 bz = static_cast<std::uint32_t>(z >> e);
      if (bx != last_bx || by != last_by || bz != last_bz || last == BlockStore::kNone) {
        last = store.find_or_allocate(bx, by, bz);
        last_bx = bx;
        last_by = by;
        last_bz = bz;
      }
      const std::uint32_t b = last;
      counts.overflow += b == BlockStore::kNone;
      st.ids[k] =
          b == BlockStore::kNone ? BlockStore::kNone : BlockStore::slot_of(b, local_index(x, y, z));
    }
  }
  // In groups at fixed places of the frame (the staging areas start at multiples of the group),
  // so chunks and wide slices number the voxels alike. A group that may not fit is numbered in
  // point order, each voxel checked: the first come are kept.
  static_assert(Staging::kChunk % BlockStore::kTouchGroup == 0);
  for (std::size_t g0 = 0; g0 < count; g0 += BlockStore::kTouchGroup) {
    const std::size_t g = std::min(BlockStore::kTouchGroup, count - g0);
    if (store.active_count() + g <= store.active_capacity()) {
      store.touch_all(st.ids.data() + g0, g);
      continue;
    }
    for (std::size_t k = g0; k < g0 + g; ++k) {
      const std::uint32_t slot = st.ids[k];
      if (slot == BlockStore::kNone) continue;
      const std::uint32_t id = store.touch(BlockStore::block_of(slot), BlockStore::local_of(slot));
      counts.overflow += id == BlockStore::kNone;
      st.ids[k] = id;
    }
  }
  store.reset_entered(first);
}

}  // namespace

Pipeline::Pipeline(const Grid& grid, std::vector<Device*> devices,
                   std::vector<AggregatorRegistration> aggregators,
                   std::vector<std::unique_ptr<ProcessorNode>> processors,
                   const PipelineOptions& options)
    : grid_(grid), executor_(options.threads), impl_(std::make_unique<Impl>()) {
  Impl& im = *impl_;
  im.devices = std::move(devices);
  im.frames.resize(im.devices.size());
  im.thread_counts.resize(static_cast<std::size_t>(executor_.threads()));
  im.thread_missing.resize(static_cast<std::size_t>(executor_.threads()));
  for (auto& p : processors) {
    im.processors.push_back(std::move(p));
    im.projection_device.push_back(std::nullopt);
  }

  // --- inserters: one step per (device, inserter); data inputs checked against the device ---
  std::set<std::string> device_names;
  for (std::size_t d = 0; d < im.devices.size(); ++d) {
    const Device& dev = *im.devices[d];
    if (!device_names.insert(dev.name()).second)
      throw BuildError("two devices are named " + quoted(dev.name()));
    if (dev.inserters().empty() && dev.projections().empty())
      throw BuildError("device " + quoted(dev.name()) + " has no inserter registered");
    for (const auto& node : dev.projections()) {
      node->set_name(dev.name() + "/" + node->module());
      im.processors.push_back(node);
      im.projection_device.push_back(d);
    }
    const auto check_data_in = [&](const std::string& who, const BoundSlot& s) {
      const auto it = std::find_if(dev.fields().begin(), dev.fields().end(),
                                   [&](const FieldDecl& f) { return f.name == s.field; });
      if (it == dev.fields().end()) {
        std::vector<std::string> names;
        for (const FieldDecl& f : dev.fields()) names.push_back(f.name);
        throw BuildError("inserter " + quoted(who) + " reads frame field " + quoted(s.field) +
                         " but device " + quoted(dev.name()) + " provides only: " + join(names));
      }
      if (it->type != s.type) {
        throw BuildError("inserter " + quoted(who) + " reads frame field " + quoted(s.field) +
                         " as " + std::string(name_of(s.type)) + " but device " +
                         quoted(dev.name()) + " provides it as " + std::string(name_of(it->type)));
      }
    };
    for (const auto& node : dev.projections()) {
      for (const BoundSlot& s : node->slots()) {
        if (s.role == Role::data_in) check_data_in(node->module(), s);
      }
    }
    for (const auto& node : dev.inserters()) {
      const std::string who = dev.name() + "/" + node->module();
      for (const BoundSlot& s : node->slots()) {
        if (s.role == Role::model_in) {
          throw BuildError("inserter " + quoted(who) + " declares model input " + quoted(s.field) +
                           ": point-driven inserters read only their frame");
        }
        if (s.role == Role::data_in) check_data_in(who, s);
      }
      im.inserts.push_back(
          {d,
           node,
           std::make_unique<Staging>(node->slots().size(), node->staging_capacity(grid_.n())),
           {},
           {},
           std::vector<const void*>(node->slots().size(), nullptr)});
      inserter_stats_.push_back({dev.name(), node->module(), {}, {}});
    }
  }

  // --- who writes what ------------------------------------------------------------------------
  std::vector<std::string> field_order;  // first appearance, for a stable layout and report
  std::map<std::string, std::vector<Writer>> writers;
  const auto add_writer = [&](const std::string& field, Writer w) {
    if (writers.find(field) == writers.end()) field_order.push_back(field);
    writers[field].push_back(std::move(w));
  };
  for (std::size_t i = 0; i < im.inserts.size(); ++i) {
    const auto& st = im.inserts[i];
    for (const BoundSlot& s : st.node->slots()) {
      if (s.role == Role::model_out) {
        add_writer(s.field,
                   {im.devices[st.device]->name() + "/" + st.node->module(), s.type, false, i});
      }
    }
  }
  for (std::size_t p = 0; p < im.processors.size(); ++p) {
    for (const BoundSlot& s : im.processors[p]->slots()) {
      if (s.role == Role::data_in && !im.projection_device[p]) {
        throw BuildError("processor " + quoted(im.processors[p]->module()) +
                         " declares data input " + quoted(s.field) +
                         ": processors read only the model");
      }
      if (s.role == Role::model_out)
        add_writer(s.field, {im.processors[p]->module(), s.type, true, p});
    }
  }

  // --- which aggregator governs which field -------------------------------------------------
  std::map<std::string, std::size_t> governor;
  for (std::size_t a = 0; a < aggregators.size(); ++a) {
    const AggregatorRegistration& reg = aggregators[a];
    if (reg.fields.empty())
      throw BuildError("aggregator " + quoted(reg.module) + " governs no field");
    for (const std::string& f : reg.fields) {
      const auto [it, fresh] = governor.emplace(f, a);
      if (!fresh) {
        throw BuildError("field " + quoted(f) + " is governed by two aggregators: " +
                         quoted(aggregators[it->second].module) + " and " + quoted(reg.module));
      }
      const auto w = writers.find(f);
      if (w == writers.end()) {
        throw BuildError("aggregator " + quoted(reg.module) + " governs field " + quoted(f) +
                         ", which no inserter writes");
      }
      for (const Writer& wr : w->second) {
        if (wr.is_processor) {
          throw BuildError("aggregator " + quoted(reg.module) + " governs field " + quoted(f) +
                           ", but processor " + quoted(wr.name) +
                           " writes it (aggregators govern inserter output)");
        }
      }
    }
  }

  // --- every written field: one writer, or an aggregator; one type ----------------------------
  for (const std::string& f : field_order) {
    const std::vector<Writer>& ws = writers[f];
    for (const Writer& w : ws) {
      if (w.type != ws.front().type) {
        throw BuildError("type mismatch on field " + quoted(f) + ": " + quoted(ws.front().name) +
                         " writes " + std::string(name_of(ws.front().type)) + " but " +
                         quoted(w.name) + " writes " + std::string(name_of(w.type)));
      }
    }
    if (ws.size() > 1 && governor.find(f) == governor.end()) {
      throw BuildError("field " + quoted(f) + " is written by " + quoted(ws[0].name) + " and " +
                       quoted(ws[1].name) + " but no aggregator governs it");
    }
  }

  // --- aggregator nodes: per registration, split by value type, at most three fields each ---
  std::vector<ColumnSpec> columns;
  std::map<std::string, std::size_t> field_index;
  const auto add_field = [&](const std::string& name, const ColumnSpec& spec, FieldType type,
                             std::string aggregator) {
    FieldInfo info{name, type, spec.lifetime, columns.size(), {}, std::move(aggregator)};
    for (const Writer& w : writers[name]) info.writers.push_back(w.name);
    field_index[name] = fields_.size();
    fields_.push_back(std::move(info));
    columns.push_back(spec);
  };
  const auto add_group = [&](const std::string& module, std::vector<std::string> group,
                             std::unique_ptr<AggregatorNode> node, bool implicit) {
    const std::string label = module + "(" + join(group, ",") + ")";
    const std::size_t state = columns.size();
    columns.push_back(node->state_column(label + ".state"));
    std::vector<std::size_t> outs;
    for (const std::string& f : group) {
      outs.push_back(columns.size());
      add_field(f, node->output_column(f), node->output_type(),
                implicit ? module + " (implicit)" : module);
    }
    node->bind(state, std::move(outs));
    im.aggregators.push_back({label, std::move(group), std::move(node)});
  };
  // Fields of one registration share a node (and its per-voxel shared state) when they have
  // the same type and the same writers, so every point feeds all of a node's fields at once.
  const auto writer_set = [&](const std::string& f) {
    std::vector<std::size_t> ids;
    for (const Writer& w : writers[f]) ids.push_back(w.index);
    return ids;
  };
  for (const AggregatorRegistration& reg : aggregators) {
    std::vector<std::string> pending = reg.fields;
    while (!pending.empty()) {
      const FieldType t = writers[pending.front()].front().type;
      const auto ws = writer_set(pending.front());
      std::vector<std::string> group, rest;
      for (const std::string& f : pending) {
        const bool same = writers[f].front().type == t && writer_set(f) == ws && group.size() < 3;
        (same ? group : rest).push_back(f);
      }
      auto node = reg.make(t, group.size());
      if (!node) {
        throw BuildError("aggregator " + quoted(reg.module) + " cannot aggregate field " +
                         quoted(group.front()) + " of type " + std::string(name_of(t)));
      }
      add_group(reg.module, std::move(group), std::move(node), false);
      pending = std::move(rest);
    }
  }
  for (const std::string& f : field_order) {
    const Writer& w = writers[f].front();
    if (w.is_processor || governor.count(f) != 0) continue;
    add_group("latest", {f}, make_aggregator_node(Latest{}, w.type, 1),
              true);  // single inserter writer
  }
  for (const std::string& f : field_order) {
    const Writer& w = writers[f].front();
    if (!w.is_processor) continue;
    ColumnSpec spec = visit_field_type(w.type, [&](auto tag) {
      using T = decltype(tag);
      return ColumnSpec{f, sizeof(T), alignof(T), Lifetime::frame, bytes_of(no_value<T>())};
    });
    add_field(f, spec, w.type, "");
  }

  // --- readers: every model input must be written, with the type it is read as --------------
  const auto check_read = [&](const std::string& module, const BoundSlot& s) {
    const auto it = field_index.find(s.field);
    if (it == field_index.end()) {
      throw BuildError("module " + quoted(module) + " reads field " + quoted(s.field) +
                       ", which no module writes");
    }
    const FieldInfo& f = fields_[it->second];
    if (f.type != s.type) {
      throw BuildError("type mismatch on field " + quoted(s.field) + ": module " + quoted(module) +
                       " reads it as " + std::string(name_of(s.type)) + " but it holds " +
                       std::string(name_of(f.type)) +
                       (f.aggregator.empty() ? "" : " (the output of " + f.aggregator + ")"));
    }
  };
  for (const auto& p : im.processors) {
    for (const BoundSlot& s : p->slots()) {
      if (s.role == Role::model_in) check_read(p->module(), s);
    }
    if (p->extra_reads().size() > ProcessorNode::kMaxExtraReads) {
      throw BuildError("processor " + quoted(p->module()) + " reads more than 16 extra fields");
    }
    for (const std::string& f : p->extra_reads()) {
      if (field_index.find(f) == field_index.end()) {
        throw BuildError("module " + quoted(p->module()) + " reads field " + quoted(f) +
                         ", which no module writes");
      }
    }
  }

  // --- order: stage, then data dependency (writer before reader), ties by registration -------
  std::vector<GraphNode> nodes;
  std::vector<std::vector<Edge>> edges;
  const std::size_t agg0 = im.inserts.size(), proc0 = agg0 + im.aggregators.size();
  for (std::size_t i = 0; i < im.inserts.size(); ++i)
    nodes.push_back({0, inserter_stats_[i].device + "/" + inserter_stats_[i].module});
  for (const auto& a : im.aggregators) nodes.push_back({1, a.name});
  for (const auto& p : im.processors) nodes.push_back({2, p->module()});
  edges.resize(nodes.size());
  std::map<std::string, std::size_t> producer;  // field -> node that finalises it
  for (std::size_t a = 0; a < im.aggregators.size(); ++a) {
    for (const std::string& f : im.aggregators[a].fields) {
      producer[f] = agg0 + a;
      for (const Writer& w : writers[f]) edges[w.index].push_back({agg0 + a, f});
    }
  }
  for (const std::string& f : field_order) {
    const Writer& w = writers[f].front();
    if (w.is_processor) producer[f] = proc0 + w.index;
  }
  for (std::size_t p = 0; p < im.processors.size(); ++p) {
    std::vector<std::string> reads = im.processors[p]->extra_reads();
    for (const BoundSlot& s : im.processors[p]->slots()) {
      if (s.role == Role::model_in) reads.push_back(s.field);
    }
    for (const std::string& f : reads) {
      const std::size_t from = producer.at(f);
      if (from == proc0 + p) {
        throw BuildError("dependency cycle: " + quoted(nodes[from].name) + " reads field " +
                         quoted(f) + ", which it writes");
      }
      edges[from].push_back({proc0 + p, f});
    }
  }
  std::vector<int> indegree(nodes.size(), 0);
  for (const auto& out : edges) {
    for (const Edge& e : out) ++indegree[e.to];
  }
  using Key = std::pair<int, std::size_t>;  // (stage, registration order)
  std::priority_queue<Key, std::vector<Key>, std::greater<>> ready;
  for (std::size_t n = 0; n < nodes.size(); ++n) {
    if (indegree[n] == 0) ready.push({nodes[n].stage, n});
  }
  std::vector<std::size_t> sorted;
  while (!ready.empty()) {
    const std::size_t n = ready.top().second;
    ready.pop();
    sorted.push_back(n);
    for (const Edge& e : edges[n]) {
      if (--indegree[e.to] == 0) ready.push({nodes[e.to].stage, e.to});
    }
  }
  if (sorted.size() != nodes.size()) {
    // Walk backwards along unresolved edges until a node repeats: that loop is the cycle.
    std::vector<std::vector<std::pair<std::size_t, std::string>>> incoming(nodes.size());
    for (std::size_t n = 0; n < nodes.size(); ++n) {
      for (const Edge& e : edges[n]) {
        if (indegree[n] > 0 && indegree[e.to] > 0) incoming[e.to].push_back({n, e.field});
      }
    }
    std::size_t at = 0;
    while (indegree[at] == 0) ++at;
    std::vector<std::size_t> path;
    std::vector<int> seen(nodes.size(), -1);
    while (seen[at] < 0) {
      seen[at] = static_cast<int>(path.size());
      path.push_back(at);
      at = incoming[at].front().first;
    }
    std::string text;
    for (std::size_t i = static_cast<std::size_t>(seen[at]); i < path.size(); ++i) {
      const std::size_t reader = path[i];
      const auto& in = incoming[reader].front();
      text += (text.empty() ? "" : ", ") + quoted(nodes[reader].name) + " reads " +
              quoted(in.second) + " written by " + quoted(nodes[in.first].name);
    }
    throw BuildError("dependency cycle: " + text);
  }
  for (std::size_t n : sorted) {
    StepInfo info{StepInfo::Stage::insert, nodes[n].name, {}, {}};
    if (n < agg0) {
      im.order.push_back({StepInfo::Stage::insert, n});
      for (const BoundSlot& s : im.inserts[n].node->slots()) {
        (s.role == Role::data_in ? info.reads : info.writes)
            .push_back(s.role == Role::data_in ? "frame." + s.field : s.field);
      }
    } else if (n < proc0) {
      info.stage = StepInfo::Stage::aggregate;
      im.order.push_back({StepInfo::Stage::aggregate, n - agg0});
      info.writes = im.aggregators[n - agg0].fields;
    } else {
      info.stage = StepInfo::Stage::process;
      im.order.push_back({StepInfo::Stage::process, n - proc0});
      const auto& p = im.processors[n - proc0];
      for (const BoundSlot& s : p->slots()) {
        if (s.role == Role::data_in) {
          info.reads.push_back("frame." + s.field);
        } else {
          (s.role == Role::model_in ? info.reads : info.writes).push_back(s.field);
        }
      }
      for (const std::string& f : p->extra_reads()) info.reads.push_back(f);
    }
    step_info_.push_back(std::move(info));
  }

  // --- memory: the block pool, staging areas, bindings -------------------------------------
  store_ = std::make_unique<BlockStore>(
      grid_, std::move(columns), StoreCapacity{options.block_capacity, options.active_capacity});
  for (auto& p : im.processors) {
    std::vector<std::size_t> slot_columns, extra_columns;
    std::vector<FieldType> extra_types;
    for (const BoundSlot& s : p->slots()) {
      slot_columns.push_back(s.role == Role::data_in ? SIZE_MAX
                                                     : fields_[field_index.at(s.field)].column);
    }
    for (const std::string& f : p->extra_reads()) {
      extra_columns.push_back(fields_[field_index.at(f)].column);
      extra_types.push_back(fields_[field_index.at(f)].type);
    }
    p->bind(std::move(slot_columns), std::move(extra_columns), std::move(extra_types));
    p->reserve(options.active_capacity, executor_.threads());
  }
  for (auto& st : im.inserts) {
    const auto& slots = st.node->slots();
    for (std::size_t j = 0; j < slots.size(); ++j) {
      if (slots[j].role != Role::model_out) continue;
      st.staging->values[j].assign(st.staging->capacity * size_of(slots[j].type), std::byte{0});
      im.staging_bytes += st.staging->values[j].size();
    }
    im.staging_bytes += st.staging->capacity * 4 * sizeof(std::uint32_t);
    if (executor_.threads() > 1 && !st.node->expanding()) {
      for (auto& w : st.wide) {
        w = std::make_unique<Staging>(slots.size(), kWideEntries);
        for (std::size_t j = 0; j < slots.size(); ++j) {
          if (slots[j].role != Role::model_out) continue;
          w->values[j].assign(w->capacity * size_of(slots[j].type), std::byte{0});
          im.staging_bytes += w->values[j].size();
        }
        im.staging_bytes += w->capacity * 4 * sizeof(std::uint32_t);
      }
    }
    if (st.node->expanding()) {
      // Voxels already staged this cycle: one bit per grid voxel (per thread) on small grids,
      // per pool block on large ones.
      st.staging->block_cache.assign(Staging::kBlockCache, {});
      const auto n = static_cast<std::size_t>(grid_.n());
      if (n <= kDenseRayBitsMaxN) {
        st.staging->dense_sets = static_cast<std::size_t>(executor_.threads());
        // One 64-bit word per block of the grid (ray_inserter_node.hpp lays them out so).
        const std::size_t nb = BlockStore::blocks_per_axis(grid_.n());
        st.staging->dense_bits.assign(st.staging->dense_sets * nb * nb * nb, 0);
        im.staging_bytes += st.staging->dense_bits.size() * sizeof(std::uint64_t);
        st.staging->ray_lanes.resize(st.staging->dense_sets);
        im.staging_bytes += st.staging->dense_sets * sizeof(RayLanesScratch);
      } else {
        st.staging->block_bits.assign(options.block_capacity, 0);
        st.staging->block_stamp.assign(options.block_capacity, 0);
        im.staging_bytes +=
            options.block_capacity * (sizeof(std::uint64_t) + sizeof(std::uint32_t));
      }
    }
    for (const auto& a : im.aggregators) {
      Impl::Feed feed{a.node.get()};
      bool any = false;
      for (std::size_t g = 0; g < a.fields.size(); ++g) {
        for (std::size_t j = 0; j < slots.size(); ++j) {
          if (slots[j].role == Role::model_out && slots[j].field == a.fields[g]) {
            feed.staging_slot[g] = static_cast<int>(j);
            any = true;
          }
        }
      }
      if (any) st.feeds.push_back(feed);
    }
  }
}

Pipeline::~Pipeline() = default;

const FieldInfo* Pipeline::field(std::string_view name) const {
  for (const FieldInfo& f : fields_) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

void Pipeline::reset() {
  store_->reset_frame();
}

void Pipeline::run_inserter(std::size_t index) {
  Impl::InsertStep& step = impl_->inserts[index];
  InserterStats& stats = inserter_stats_[index];
  const std::optional<PointFrame>& frame = impl_->frames[step.device];
  if (!frame) return;
  InsertCounts& c = stats.cycle;
  c.frames = 1;
  const auto& slots = step.node->slots();
  for (std::size_t j = 0; j < slots.size(); ++j) {
    step.data_columns[j] = nullptr;
    if (slots[j].role != Role::data_in) continue;
    const FrameColumn* col = frame->find(slots[j].field);
    if (col == nullptr || col->type != slots[j].type ||
        (col->data == nullptr && frame->count > 0)) {
      c.frames_rejected = 1;
      return;
    }
    step.data_columns[j] = col->data;
  }
  const Device& dev = *impl_->devices[step.device];
  InsertContext ctx;
  const Eigen::Isometry3d pose = dev.pose_at(frame->stamp_s);
  ctx.R_world_sensor = pose.rotation().cast<float>();
  ctx.t_world_sensor = pose.translation().cast<float>();
  ctx.weight = dev.weight();
  ctx.stamp_s = frame->stamp_s;
  Staging& st = *step.staging;
  const auto feed_aggregators = [&](std::size_t m) {
    for (const Impl::Feed& feed : step.feeds) feed.accumulate(*store_, st, m, ctx.weight);
  };
  c.points = frame->count;
  if (step.node->expanding()) {
    // The node finds the active-set numbers itself; drops are counted once per point.
    if (++st.cycle == 0) {  // the stamps wrapped around: forget them all
      std::fill(st.block_stamp.begin(), st.block_stamp.end(), 0u);
      st.cycle = 1;
    }
    st.expand_phase = 0;
    for (std::size_t cursor = 0; st.expand_phase != 2;) {
      store_->make_room(st.capacity);
      const std::size_t first = store_->active_count();
      const std::size_t m = step.node->run_expanding(step.data_columns.data(), cursor, frame->count,
                                                     st, ctx, grid_, *store_, c, executor_);
      store_->reset_entered(first);
      feed_aggregators(m);
    }
    c.inserted = c.points - (c.non_finite + c.out_of_grid + c.not_placed);
    return;
  }
  if (step.wide[0] && frame->count > Staging::kChunk) {
    run_wide(index, frame->count, ctx, c);
  } else {
    for (std::size_t begin = 0; begin < frame->count; begin += Staging::kChunk) {
      const std::size_t m = std::min(Staging::kChunk, frame->count - begin);
      step.node->run(step.data_columns.data(), begin, m, st, ctx, grid_.mapping());
      allocate_and_touch(*store_, st, m, find_slots(*store_, st, 0, m, c), c);
      feed_aggregators(m);
    }
  }
  c.inserted = c.points - c.dropped();
}

// The same result as the chunk loop, in slices of kWideEntries points. Per slice: the kernel and
// the block lookups in parallel; the allocations and active-set numbers in point order on one
// thread; then every aggregator, in slice order. The numbering of slice s runs beside the
// accumulation of slice s - 1 and the kernel of slice s + 1, which touch neither the block index
// nor the active set; the lookups of slice s + 1 follow once slice s allocated its blocks, or
// run beside its numbering when it allocates none.
void Pipeline::run_wide(std::size_t index, std::size_t points, const InsertContext& ctx,
                        InsertCounts& c) {
  const Impl::InsertStep& step = impl_->inserts[index];
  const Grid::Mapping& mapping = grid_.mapping();
  const std::size_t slices = (points + kWideEntries - 1) / kWideEntries;
  const auto area = [&](std::size_t s) -> Staging& { return *step.wide[s % step.wide.size()]; };
  const auto count_of = [&](std::size_t s) {
    return std::min(kWideEntries, points - s * kWideEntries);
  };
  const auto chunks_of = [&](std::size_t s) {
    return (count_of(s) + Staging::kChunk - 1) / Staging::kChunk;
  };
  const auto kernel = [&](std::size_t s, std::size_t ch) {
    const std::size_t off = ch * Staging::kChunk;
    const std::size_t n = std::min(Staging::kChunk, count_of(s) - off);
    step.node->run(step.data_columns.data(), s * kWideEntries + off, n, area(s), ctx, mapping, off);
  };
  // Voxels of the slice looked up last whose block was missing (read by its numbering, before
  // the next slice's lookups).
  std::size_t missing = 0;
  // The lookups of a slice, chunk by chunk on whichever thread, into per-thread counts.
  const auto clear_counts = [&] {
    std::fill(impl_->thread_counts.begin(), impl_->thread_counts.end(), InsertCounts{});
    std::fill(impl_->thread_missing.begin(), impl_->thread_missing.end(), 0);
  };
  const auto find_chunks = [&](std::size_t s, std::size_t c0, std::size_t c1) {
    const auto t = static_cast<std::size_t>(executor_.thread_index());
    impl_->thread_missing[t] +=
        find_slots(*store_, area(s), c0 * Staging::kChunk,
                   std::min(count_of(s), c1 * Staging::kChunk), impl_->thread_counts[t]);
  };
  const auto sum_counts = [&] {
    missing = 0;
    for (std::size_t t = 0; t < impl_->thread_counts.size(); ++t) {
      c += impl_->thread_counts[t];
      missing += impl_->thread_missing[t];
    }
  };
  const auto find = [&](std::size_t s) {
    clear_counts();
    executor_.parallel_for(chunks_of(s), 4,
                           [&](std::size_t c0, std::size_t c1) { find_chunks(s, c0, c1); });
    sum_counts();
  };
  const auto accumulate = [&](std::size_t s, std::size_t feed) {
    step.feeds[feed].accumulate(*store_, area(s), count_of(s), ctx.weight);
  };

  executor_.parallel_for(chunks_of(0), 4, [&](std::size_t c0, std::size_t c1) {
    for (std::size_t ch = c0; ch < c1; ++ch) kernel(0, ch);
  });
  find(0);
  // Overflow counted by the numbering, apart from `c`, which the lookups add to between passes.
  InsertCounts numbered;
  for (std::size_t s = 0; s < slices; ++s) {
    // Tasks: 0 numbers slice s, then one per aggregator of slice s - 1, then one per kernel
    // chunk of slice s + 1. When slice s allocates no block (a scene seen before), the index
    // stays as it is while it is numbered: each kernel chunk of slice s + 1 is followed by its
    // lookups in the same task, on the core that has its points in cache, and no pass of
    // lookups waits for the numbering.
    const std::size_t feeds = s > 0 ? step.feeds.size() : 0;
    const std::size_t next = s + 1 < slices ? chunks_of(s + 1) : 0;
    const bool look_up_beside = missing == 0;
    if (look_up_beside) clear_counts();
    executor_.parallel_for(1 + feeds + next, 1, [&](std::size_t i0, std::size_t i1) {
      for (std::size_t i = i0; i < i1; ++i) {
        if (i == 0) {
          allocate_and_touch(*store_, area(s), count_of(s), missing, numbered);
        } else if (i <= feeds) {
          accumulate(s - 1, i - 1);
        } else {
          const std::size_t ch = i - 1 - feeds;
          kernel(s + 1, ch);
          if (look_up_beside) find_chunks(s + 1, ch, ch + 1);
        }
      }
    });
    if (next == 0) continue;
    if (look_up_beside) {
      sum_counts();
    } else {
      find(s + 1);
    }
  }
  executor_.parallel_for(step.feeds.size(), 1, [&](std::size_t f0, std::size_t f1) {
    for (std::size_t f = f0; f < f1; ++f) accumulate(slices - 1, f);
  });
  c += numbered;
}

void Pipeline::execute() {
  const auto t_cycle = Clock::now();
  auto t = Clock::now();
  reset();
  timings_[static_cast<std::size_t>(StageId::reset)].add(elapsed_ns(t));

  for (std::size_t d = 0; d < impl_->devices.size(); ++d)
    impl_->frames[d] = impl_->devices[d]->take();
  std::array<std::int64_t, 3> stage_ns{};
  for (std::size_t i = 0; i < inserter_stats_.size(); ++i) inserter_stats_[i].cycle = {};
  for (const Impl::Step& s : impl_->order) {
    t = Clock::now();
    switch (s.stage) {
      case StepInfo::Stage::insert:
        run_inserter(s.index);
        break;
      case StepInfo::Stage::aggregate:
        impl_->aggregators[s.index].node->finalize(*store_, executor_);
        break;
      case StepInfo::Stage::process:
        if (const auto d = impl_->projection_device[s.index]) {
          auto& node = static_cast<ProjectionNode&>(*impl_->processors[s.index]);
          const std::optional<PointFrame>& f = impl_->frames[*d];
          node.set_source(f ? &*f : nullptr,
                          f ? impl_->devices[*d]->pose_at(f->stamp_s) : Eigen::Isometry3d{});
        }
        impl_->processors[s.index]->run(*store_, grid_, executor_);
        break;
    }
    stage_ns[static_cast<std::size_t>(s.stage)] += elapsed_ns(t);
  }
  for (auto& s : inserter_stats_) s.total += s.cycle;
  timings_[static_cast<std::size_t>(StageId::insert)].add(stage_ns[0]);
  timings_[static_cast<std::size_t>(StageId::aggregate)].add(stage_ns[1]);
  timings_[static_cast<std::size_t>(StageId::process)].add(stage_ns[2]);
  timings_[static_cast<std::size_t>(StageId::cycle)].add(elapsed_ns(t_cycle));
  ++cycles_;
}

void Pipeline::for_each_active(const std::function<void(VoxelIndex)>& f) const {
  for (const std::uint32_t slot : store_->active_slots()) f(store_->voxel_of_slot(slot));
}

std::size_t Pipeline::model_bytes() const {
  return store_->reserved_bytes() + impl_->staging_bytes;
}

std::string Pipeline::describe() const {
  std::ostringstream s;
  const auto mib = [](std::size_t b) { return static_cast<double>(b) / (1024.0 * 1024.0); };
  s << "grid: " << grid_.describe() << "\n";
  s << "threads: " << executor_.threads() << "\n";
  s << "stages, in execution order:\n";
  static constexpr const char* kStage[] = {"insert", "aggregate", "process"};
  for (std::size_t i = 0; i < step_info_.size(); ++i) {
    const StepInfo& st = step_info_[i];
    s << "  " << i + 1 << ". " << kStage[static_cast<int>(st.stage)] << "  " << st.name;
    if (!st.reads.empty()) s << "  reads " << join(st.reads);
    if (!st.writes.empty()) s << "  writes " << join(st.writes);
    s << "\n";
  }
  s << "fields:\n";
  for (const FieldInfo& f : fields_) {
    s << "  " << f.name << "  " << name_of(f.type) << "  "
      << (f.lifetime == Lifetime::frame ? "frame" : "persistent") << "  written by "
      << join(f.writers);
    if (!f.aggregator.empty()) s << " through " << f.aggregator;
    s << "\n";
  }
  s << "columns:\n";
  for (std::size_t c = 0; c < store_->column_count(); ++c) {
    const ColumnSpec& spec = store_->column_spec(c);
    s << "  " << spec.name << "  " << spec.element_bytes << " B/voxel  "
      << (spec.lifetime == Lifetime::frame ? "active set" : "per block") << "\n";
  }
  s << "memory: " << store_->block_capacity() << " blocks of " << BlockStore::kVoxels << " voxels ("
    << store_->block_bytes() << " B of persistent fields each), active set of "
    << store_->active_capacity() << " voxels; blocks indexed "
    << (store_->has_direct_index() ? "directly" : "by hash") << ", voxels numbered "
    << (store_->direct_numbers() ? "in a table per block" : "in a hash table") << "; model "
    << mib(model_bytes()) << " MiB reserved\n";
  return s.str();
}

}  // namespace sc
