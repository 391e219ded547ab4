"""Farm membership and role, checked on every farmer API call.

Querysets are scoped to the caller's farms (so another farm's objects are a
404, not a 403 that would tell they exist); roles decide what a member may do.
"""

from collections.abc import Collection

from rest_framework.exceptions import PermissionDenied
from rest_framework.permissions import SAFE_METHODS, BasePermission

from fleet.models import CAN_COMMAND, CAN_MANAGE, Farm, Membership


def farms_of(user):
    if not user.is_authenticated:
        return Farm.objects.none()
    return Farm.objects.filter(memberships__user=user)


def role_in(user, farm_id: int) -> str | None:
    if not user.is_authenticated:
        return None
    return (
        Membership.objects.filter(user=user, farm_id=farm_id).values_list("role", flat=True).first()
    )


def require_role(user, farm_id: int, allowed: Collection[str], doing: str) -> str:
    role = role_in(user, farm_id)
    if role is None or role not in allowed:
        who = f"a {role}" if role else "not a member"
        raise PermissionDenied(f"you are {who} of this farm and cannot {doing}")
    return role


def require_command(user, farm_id: int) -> str:
    return require_role(user, farm_id, CAN_COMMAND, "send commands")


def require_manage(user, farm_id: int) -> str:
    return require_role(user, farm_id, CAN_MANAGE, "manage vehicles, keys or fields")


class FarmRole(BasePermission):
    """Members read; writes need the view's `write_roles` (operators and owners by default)."""

    def has_object_permission(self, request, view, obj) -> bool:
        farm_id = view.farm_id_of(obj)
        if request.method in SAFE_METHODS:
            return role_in(request.user, farm_id) is not None
        allowed = getattr(view, "write_roles", CAN_COMMAND)
        require_role(request.user, farm_id, allowed, "change this")
        return True
