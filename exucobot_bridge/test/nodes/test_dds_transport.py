"""The project's Fast DDS transport choice (nodes/dds_transport.py), without starting DDS: the
profile written, the environment it leaves, and each bad setting named."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.nodes.dds_transport import profile_xml, use_project_transport

NS = {"p": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def _env(tmp_path: Path, **extra: str) -> dict[str, str]:
    return {"XDG_CACHE_HOME": str(tmp_path), **extra}


def test_the_default_is_udpv4_bound_to_loopback_without_shared_memory(tmp_path):
    env = _env(tmp_path, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    choice = use_project_transport(env)
    assert choice.interfaces == ("127.0.0.1",) and choice.peers == ()
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(choice.profile_path)
    # LOCALHOST would make rmw_fastrtps replace the profile's transports (shared memory again)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    root = ET.parse(choice.profile_path).getroot()
    (descriptor,) = root.findall("p:transport_descriptors/p:transport_descriptor", NS)
    assert descriptor.findtext("p:type", namespaces=NS) == "UDPv4"
    assert [a.text for a in descriptor.findall("p:interfaceWhiteList/p:address", NS)] == \
        ["127.0.0.1"]
    (participant,) = root.findall("p:participant", NS)
    assert participant.get("is_default_profile") == "true"
    assert participant.findtext("p:rtps/p:useBuiltinTransports", namespaces=NS) == "false"
    assert participant.findtext("p:rtps/p:userTransports/p:transport_id", namespaces=NS) == \
        descriptor.findtext("p:transport_id", namespaces=NS)
    peers = participant.findall("p:rtps/p:builtin/p:initialPeersList/p:locator/p:udpv4/"
                                "p:address", NS)
    assert [a.text for a in peers] == ["127.0.0.1"]
    # announced every 0.5 s, not Fast DDS's 3 s: a peer that missed the first exchange is met
    # within 0.5 s (unicast discovery, no multicast)
    announcement = participant.find("p:rtps/p:builtin/p:discovery_config/p:leaseAnnouncement",
                                    NS)
    assert announcement is not None
    assert (int(announcement.findtext("p:sec", namespaces=NS)),
            int(announcement.findtext("p:nanosec", namespaces=NS))) == (0, 500_000_000)


def test_the_same_choice_twice_is_the_same_file_and_a_child_process_chooses_again(tmp_path):
    env = _env(tmp_path)
    first = use_project_transport(env)
    second = use_project_transport(env)  # what a child process inheriting `env` does
    assert first == second and first.profile_path is not None
    assert first.profile_path.read_text() == profile_xml(("127.0.0.1",), ())


def test_a_link_opens_this_pcs_address_and_names_the_peer(tmp_path):
    env = _env(tmp_path, EXUCOBOT_DDS_INTERFACES="127.0.0.2", ROS_STATIC_PEERS="10.0.0.2")
    choice = use_project_transport(env)
    assert choice.interfaces == ("127.0.0.1", "127.0.0.2") and choice.peers == ("10.0.0.2",)
    assert "UDPv4 on 127.0.0.1, 127.0.0.2, initial peers 10.0.0.2" in choice.describe()
    text = choice.profile_path.read_text()
    assert "<address>127.0.0.2</address>" in text and "<address>10.0.0.2</address>" in text


def test_a_users_own_profile_is_kept_untouched(tmp_path):
    own = tmp_path / "mine.xml"
    env = _env(tmp_path / "cache", FASTRTPS_DEFAULT_PROFILES_FILE=str(own),
               ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET")
    choice = use_project_transport(env)
    assert choice.profile_path is None and "user's" in choice.describe()
    assert env == _env(tmp_path / "cache", FASTRTPS_DEFAULT_PROFILES_FILE=str(own),
                       ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET")


@pytest.mark.parametrize(("extra", "named"), [
    ({"EXUCOBOT_DDS_INTERFACES": "192.168.10.one"},
     "EXUCOBOT_DDS_INTERFACES='192.168.10.one': '192.168.10.one' is not an IPv4 address"),
    ({"EXUCOBOT_DDS_INTERFACES": "203.0.113.77"},
     "EXUCOBOT_DDS_INTERFACES: 203.0.113.77 is not an address of this machine"),
    ({"ROS_STATIC_PEERS": "192.168.10.2"},
     "ROS_STATIC_PEERS='192.168.10.2' names another PC, but the transport accepts loopback "
     "only: set EXUCOBOT_DDS_INTERFACES"),
    ({"ROS_STATIC_PEERS": "vr-pc.local", "EXUCOBOT_DDS_INTERFACES": "127.0.0.2"},
     "'vr-pc.local' is not an IPv4 address"),
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"},
     "ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET, but the transport accepts loopback only"),
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LAN"}, "ROS_AUTOMATIC_DISCOVERY_RANGE='LAN'"),
])
def test_a_bad_transport_setting_is_named_and_nothing_is_chosen(tmp_path, extra, named):
    env = _env(tmp_path, **extra)
    with pytest.raises(ConfigError, match=None) as info:
        use_project_transport(env)
    assert named in str(info.value)
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in env
