// A ROS 2 node of the other vendor: eProsima Fast DDS (ROS 2's default middleware), its types
// serialized by Fast CDR field by field from the ROS 2 message definitions, on loopback only.
//   sc_fastdds_peer publish DOMAIN MESSAGES   PointCloud2 on rt/fastdds/points and LaserScan on
//                                             rt/fastdds/scan, MESSAGES of each (reliable)
//   sc_fastdds_peer echo DOMAIN TOPIC OUT [best-effort]
//                                             takes one PointCloud2 from TOPIC (reliable, or
//                                             best effort as ROS 2's sensor data) and writes its
//                                             header and fields as text, then its data, to OUT
// Values follow from the point and message numbers (tests/ros2/peer_cloud.hpp's formula);
// message m is stamped m + 1 s.
#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
using eprosima::fastcdr::Cdr;
using eprosima::fastcdr::FastBuffer;

namespace {

struct Header {
  std::int32_t sec = 0;
  std::uint32_t nanosec = 0;
  std::string frame_id;
  void write(Cdr& c) const { c << sec << nanosec << frame_id; }
  void read(Cdr& c) { c >> sec >> nanosec >> frame_id; }
};

struct PointField {
  std::string name;
  std::uint32_t offset = 0;
  std::uint8_t datatype = 0;
  std::uint32_t count = 1;
};

struct PointCloud2 {
  Header header;
  std::uint32_t height = 1, width = 0;
  std::vector<PointField> fields;
  bool is_bigendian = false;
  std::uint32_t point_step = 0, row_step = 0;
  std::vector<std::uint8_t> data;
  bool is_dense = true;
  void write(Cdr& c) const {
    header.write(c);
    c << height << width << static_cast<std::uint32_t>(fields.size());
    for (const PointField& f : fields) c << f.name << f.offset << f.datatype << f.count;
    c << is_bigendian << point_step << row_step << data << is_dense;
  }
  void read(Cdr& c) {
    header.read(c);
    std::uint32_t n = 0;
    c >> height >> width >> n;
    fields.resize(n);
    for (PointField& f : fields) c >> f.name >> f.offset >> f.datatype >> f.count;
    c >> is_bigendian >> point_step >> row_step >> data >> is_dense;
  }
  std::size_t size() const {
    return 256 + header.frame_id.size() + fields.size() * 64 + data.size();
  }
};

struct LaserScan {
  Header header;
  float angle_min = 0, angle_max = 0, angle_increment = 0, time_increment = 0, scan_time = 0,
        range_min = 0, range_max = 0;
  std::vector<float> ranges, intensities;
  void write(Cdr& c) const {
    header.write(c);
    c << angle_min << angle_max << angle_increment << time_increment << scan_time << range_min
      << range_max << ranges << intensities;
  }
  void read(Cdr& c) {
    header.read(c);
    c >> angle_min >> angle_max >> angle_increment >> time_increment >> scan_time >> range_min >>
        range_max >> ranges >> intensities;
  }
  std::size_t size() const {
    return 128 + header.frame_id.size() + 4 * (ranges.size() + intensities.size());
  }
};

// A ROS 2 type as Fast DDS sees it: its DDS name, Fast CDR for the bytes.
template <class M>
class RosType : public fdds::TopicDataType {
 public:
  explicit RosType(const char* name) {
    setName(name);
    m_typeSize = 1 << 24;  // unbounded sequences: a bound for the payload pools
    m_isGetKeyDefined = false;
  }
  bool serialize(void* data, rtps::SerializedPayload_t* payload) override {
    const M& m = *static_cast<M*>(data);
    FastBuffer buffer(reinterpret_cast<char*>(payload->data), payload->max_size);
    Cdr c(buffer, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
    payload->encapsulation = c.endianness() == Cdr::BIG_ENDIANNESS ? CDR_BE : CDR_LE;
    try {
      c.serialize_encapsulation();
      m.write(c);
    } catch (const std::exception&) {
      return false;
    }
    payload->length = static_cast<std::uint32_t>(c.getSerializedDataLength());
    return true;
  }
  bool deserialize(rtps::SerializedPayload_t* payload, void* data) override {
    FastBuffer buffer(reinterpret_cast<char*>(payload->data), payload->length);
    Cdr c(buffer, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
    try {
      c.read_encapsulation();
      static_cast<M*>(data)->read(c);
    } catch (const std::exception&) {
      return false;
    }
    return true;
  }
  std::function<std::uint32_t()> getSerializedSizeProvider(void* data) override {
    return [data] { return static_cast<std::uint32_t>(static_cast<M*>(data)->size()); };
  }
  void* createData() override { return new M(); }
  void deleteData(void* data) override { delete static_cast<M*>(data); }
  bool getKey(void*, rtps::InstanceHandle_t*, bool) override { return false; }
};

// A participant on loopback only: UDP on 127.0.0.1, the peers found by unicast there.
fdds::DomainParticipant* participant(int domain) {
  fdds::DomainParticipantQos q;
  q.name("sc_fastdds_peer");
  q.transport().use_builtin_transports = false;
  auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
  udp->interfaceWhiteList.emplace_back("127.0.0.1");
  q.transport().user_transports.push_back(udp);
  rtps::Locator_t peer;
  eprosima::fastrtps::rtps::IPLocator::setIPv4(peer, 127, 0, 0, 1);
  q.wire_protocol().builtin.initialPeersList.push_back(peer);
  q.wire_protocol().builtin.avoid_builtin_multicast = true;
  return fdds::DomainParticipantFactory::get_instance()->create_participant(domain, q);
}

std::vector<std::uint8_t> bytes_of(const std::vector<float>& x, const std::vector<float>& y,
                                   const std::vector<float>& z,
                                   const std::vector<std::uint8_t>& intensity) {
  std::vector<std::uint8_t> d(x.size() * 16, 0);
  for (std::size_t i = 0; i < x.size(); ++i) {
    std::memcpy(&d[16 * i], &x[i], 4);
    std::memcpy(&d[16 * i + 4], &y[i], 4);
    std::memcpy(&d[16 * i + 8], &z[i], 4);
    d[16 * i + 12] = intensity[i];
  }
  return d;
}

int publish(int domain, int messages) {
  fdds::DomainParticipant* p = participant(domain);
  if (p == nullptr) return 1;
  fdds::TypeSupport cloud_type(new RosType<PointCloud2>("sensor_msgs::msg::dds_::PointCloud2_"));
  fdds::TypeSupport scan_type(new RosType<LaserScan>("sensor_msgs::msg::dds_::LaserScan_"));
  cloud_type.register_type(p);
  scan_type.register_type(p);
  fdds::Topic* ct =
      p->create_topic("rt/fastdds/points", cloud_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Topic* st =
      p->create_topic("rt/fastdds/scan", scan_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Publisher* pub = p->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::DataWriterQos wq = fdds::DATAWRITER_QOS_DEFAULT;
  wq.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  wq.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  wq.history().depth = messages;
  // Matched here is not yet matched there: transient local, so that a reader that discovers
  // this writer after a message went out still gets it.
  wq.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  wq.publish_mode().kind = fdds::ASYNCHRONOUS_PUBLISH_MODE;
  wq.endpoint().history_memory_policy = rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  fdds::DataWriter* cw = pub->create_datawriter(ct, wq);
  fdds::DataWriter* sw = pub->create_datawriter(st, wq);
  if (cw == nullptr || sw == nullptr) return 1;
  for (int i = 0; i < 500; ++i) {
    fdds::PublicationMatchedStatus a, b;
    cw->get_publication_matched_status(a);
    sw->get_publication_matched_status(b);
    if (a.current_count > 0 && b.current_count > 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const std::size_t points = 10000;
  for (int m = 0; m < messages; ++m) {
    std::vector<float> x(points), y(points), z(points);
    std::vector<std::uint8_t> in(points);
    for (std::size_t i = 0; i < points; ++i) {
      x[i] = static_cast<float>(static_cast<double>(i) * 0.001);
      y[i] = static_cast<float>(m);
      z[i] = -static_cast<float>(i % 977);
      in[i] = static_cast<std::uint8_t>((i * 7 + static_cast<std::size_t>(m)) % 256);
    }
    PointCloud2 c;
    c.header = {m + 1, 0, "fastdds"};  // stamps from 1 s: a zero stamp means "unstamped"
    c.width = static_cast<std::uint32_t>(points);
    c.fields = {{"x", 0, 7, 1}, {"y", 4, 7, 1}, {"z", 8, 7, 1}, {"intensity", 12, 2, 1}};
    c.point_step = 16;
    c.row_step = 16 * c.width;
    c.data = bytes_of(x, y, z, in);
    cw->write(&c);
    LaserScan s;
    s.header = {m + 1, 0, "fastdds_laser"};
    s.angle_min = -1.0f;
    s.angle_increment = 0.01f;
    s.angle_max = -1.0f + 0.01f * 199;
    s.range_min = 0.05f;
    s.range_max = 20.0f;
    for (int i = 0; i < 200; ++i) s.ranges.push_back(1.0f + 0.01f * static_cast<float>(i + m));
    sw->write(&s);
  }
  for (fdds::DataWriter* w : {cw, sw}) w->wait_for_acknowledgments({10, 0});
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  p->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(p);
  return 0;
}

int echo(int domain, const std::string& topic, const std::string& out, bool best_effort) {
  fdds::DomainParticipant* p = participant(domain);
  if (p == nullptr) return 1;
  fdds::TypeSupport cloud_type(new RosType<PointCloud2>("sensor_msgs::msg::dds_::PointCloud2_"));
  cloud_type.register_type(p);
  fdds::Topic* t = p->create_topic(topic, cloud_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Subscriber* sub = p->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  fdds::DataReaderQos rq = fdds::DATAREADER_QOS_DEFAULT;
  rq.reliability().kind =
      best_effort ? fdds::BEST_EFFORT_RELIABILITY_QOS : fdds::RELIABLE_RELIABILITY_QOS;
  rq.endpoint().history_memory_policy = rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  fdds::DataReader* r = sub->create_datareader(t, rq);
  if (r == nullptr) return 1;
  PointCloud2 c;
  fdds::SampleInfo info;
  bool got = false;
  for (int i = 0; i < 1500 && !got; ++i) {
    if (r->take_next_sample(&c, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK &&
        info.valid_data) {
      got = true;
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  if (!got) {
    std::fprintf(stderr, "no PointCloud2 on %s in 15 s\n", topic.c_str());
    return 1;
  }
  std::ofstream o(out);
  o << "frame " << c.header.frame_id << " stamp " << c.header.sec << " " << c.header.nanosec
    << " height " << c.height << " width " << c.width << " point_step " << c.point_step
    << " row_step " << c.row_step << " fields " << c.fields.size() << "\n";
  for (const PointField& f : c.fields)
    o << "field " << f.name << " " << f.offset << " " << int{f.datatype} << " " << f.count << "\n";
  o << "data " << c.data.size() << "\n";
  o.write(reinterpret_cast<const char*>(c.data.data()),
          static_cast<std::streamsize>(c.data.size()));
  p->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(p);
  return o ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "";
  if (mode == "publish" && argc == 4) return publish(std::stoi(argv[2]), std::stoi(argv[3]));
  if (mode == "echo" && (argc == 5 || argc == 6))
    return echo(std::stoi(argv[2]), argv[3], argv[4],
                argc == 6 && std::string(argv[5]) == "best-effort");
  std::fprintf(stderr, "usage: %s publish DOMAIN MESSAGES | echo DOMAIN TOPIC OUT [best-effort]\n",
               argv[0]);
  return 2;
}
