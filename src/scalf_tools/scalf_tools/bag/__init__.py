"""Bag I/O: writing (`writer`), reading (`reader`, `base`), salvage of damaged bags
(`salvage`), the recorder and replay (`recorder_core`, `record_node`, `replay_core`,
`replay_node`) and message type definitions (`typesupport`). No rclpy outside the nodes.

The reading and writing API is re-exported here: `from scalf_tools.bag import open_bag`.
"""

from scalf_tools.bag.base import Bag, BagError, BagMessage, TopicInfo, mcap_file
from scalf_tools.bag.reader import RosbagsBag, open_bag
from scalf_tools.bag.salvage import SalvagedBag, ScanResult, scan_mcap
from scalf_tools.bag.writer import BagWriter, make_qos, qos_yaml

__all__ = ["Bag", "BagError", "BagMessage", "BagWriter", "RosbagsBag", "SalvagedBag",
           "ScanResult", "TopicInfo", "make_qos", "mcap_file", "open_bag", "qos_yaml",
           "scan_mcap"]
