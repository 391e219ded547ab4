from django import forms
from django.contrib import admin

from fleet.models import Farm, Field, Membership, NotificationPreference, Place
from vehicles.models import EventKind


class MembershipInline(admin.TabularInline):
    model = Membership
    extra = 0
    autocomplete_fields = ["user"]


@admin.register(Farm)
class FarmAdmin(admin.ModelAdmin):
    list_display = ["name", "slug", "lat", "lon", "utm_epsg"]
    search_fields = ["name", "slug"]
    prepopulated_fields = {"slug": ["name"]}
    inlines = [MembershipInline]


class NotificationPreferenceForm(forms.ModelForm):
    event_kind = forms.ChoiceField(choices=EventKind.choices)

    class Meta:
        model = NotificationPreference
        fields = ["event_kind", "by_email"]


class NotificationPreferenceInline(admin.TabularInline):
    """The kinds of event this member gets by e-mail."""

    model = NotificationPreference
    form = NotificationPreferenceForm
    extra = 0


@admin.register(Membership)
class MembershipAdmin(admin.ModelAdmin):
    list_display = ["user", "farm", "role"]
    list_filter = ["role", "farm"]
    search_fields = ["user__username", "farm__name"]
    inlines = [NotificationPreferenceInline]


@admin.register(Field)
class FieldAdmin(admin.ModelAdmin):
    list_display = ["name", "farm", "area_ha", "headland_m"]
    list_filter = ["farm"]
    search_fields = ["name"]
    readonly_fields = ["area_ha"]


@admin.register(Place)
class PlaceAdmin(admin.ModelAdmin):
    list_display = ["name", "kind", "farm", "lat", "lon", "radius_m"]
    list_filter = ["kind", "farm"]
    search_fields = ["name"]
