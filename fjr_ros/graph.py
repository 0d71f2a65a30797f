"""What the ROS graph says about who publishes and who calls: names of nodes, for messages."""

from rclpy.node import NodeNameNonExistentError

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


def node_names(node):
    """Fully qualified names of the nodes in the graph, as `node` sees it (with repeats)."""
    return [fully_qualified(ns, n) for n, ns in node.get_node_names_and_namespaces()]


def client_names(node, services, exclude=()):
    """Sorted names of the nodes (not in `exclude`) holding a client of any of `services`.

    What the graph can tell of who called a service: rclpy gives a service callback no caller,
    so a node that called and is still running is named by its client. A command-line tool that
    called once and exited is not in the graph any more.
    """
    found = set()
    for name, namespace in node.get_node_names_and_namespaces():
        full = fully_qualified(namespace, name)
        if full in exclude:
            continue
        try:
            clients = node.get_client_names_and_types_by_node(name, namespace)
        except NodeNameNonExistentError:  # it left the graph meanwhile
            continue
        if any(service in services for service, _ in clients):
            found.add(full)
    return sorted(found)
