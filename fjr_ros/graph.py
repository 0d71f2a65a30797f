"""What the ROS graph says about who publishes and who calls: names of nodes, for messages."""

UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'  # rmw's name of a node not yet discovered
UNNAMED = 'a node not named yet'


def publisher_names(node, topic):
    """Fully qualified names of the nodes publishing on `topic`, once per publisher, sorted.

    A publisher whose node the graph does not name yet (rmw's _NODE_NAME_UNKNOWN_: its
    endpoint is discovered before its node, for up to seconds) is UNNAMED.
    """
    return sorted(UNNAMED if e.node_name == UNKNOWN_NODE
                  else fully_qualified(e.node_namespace, e.node_name)
                  for e in node.get_publishers_info_by_topic(topic))


def fully_qualified(namespace, name):
    """'/ns/name' of a node's namespace and name."""
    return f'{namespace.rstrip("/")}/{name}'
